"""The scenario's operator: plays the scenario's script on the machine bus and judges the result.

Sends the operator command (tool-centre velocity in coordinated mode, or the
levers in manual mode, dead-man pressed) and the settings (load mass,
strategy, deflection compensation, gain scheduling, valve program), and reads
the plant truth from the rig bus to measure while the script runs: the path
error during coordinated motion and, at the end, how far the tool centre is
from the path's last point, and the energy a load-sensing pump would have
delivered; and after every lever step of a step scenario the residual
oscillation of the tool centre's height. The reference path is
anchored at the true tool centre when the run starts: with a load the crane
sags below the nominal start point, and the path is about shape.
"""

from __future__ import annotations

import math

import numpy as np

from cranehil.dbc.codec import Codec
from cranehil.dbc.vocabulary import JOINT_LEVERS, DeadMan, OnOff, OperatorMode
from cranehil.runtime.node import Node

from .path_metrics import PathError
from .scenario import Scenario, Segment

RELEASE_S = 1.0  # the lever's ramp-down after a step; the residual oscillation is measured after it


class OperatorNode(Node):
    period_s = 0.01

    def __init__(self, scenario: Scenario, codecs: dict[str, Codec]):
        super().__init__("Operator", codecs, codecs["machine"].node_addresses["Operator"])
        self.scenario = scenario
        self.path_error: PathError | None = None
        self._schedule = []
        t = scenario.lead_in_s
        for seg in scenario.segments:
            self._schedule.append((t, t + seg.duration_s, seg))
            t += seg.duration_s
        self.script_end_s = t
        self._last_tool: tuple[float, float] | None = None
        self._settling: dict[float, list[float]] = {}   # rest start → tool-centre heights
        self._truth = self.subscribe("rig", "PlantTool")
        self._energy = self.subscribe("rig", "PlantEnergy")
        self._energy_at_start: float | None = None
        self.every("machine", "OperatorCommand", self._command)
        self.every("machine", "OperatorSettings", self._settings)
        if scenario.steps is not None:
            self.every("machine", "OperatorLevers", self._levers)

    def segment(self, now: float) -> tuple[float, Segment] | None:
        for start, end, seg in self._schedule:
            if start <= now + 1e-9 < end:
                return start, seg
        return None

    def velocity(self, now: float) -> tuple[float, float]:
        current = self.segment(now)
        return (current[1].vx_m_s, current[1].vy_m_s) if current else (0.0, 0.0)

    @property
    def done(self) -> bool:
        return self.now >= self.scenario.duration_s - 1e-9

    def step(self, now: float) -> None:
        truth = self._truth.values
        if truth is None:
            return
        if self.path_error is None:  # the path starts where the (sagging) tool centre really is
            x0, y0 = truth["ToolX"], truth["ToolY"]
            sx, sy = self.scenario.start_xy
            self.path_error = PathError([(x - sx + x0, y - sy + y0) for x, y in self.scenario.waypoints])
        current = self.segment(now)
        if now < self.scenario.lead_in_s:
            return
        if self._energy_at_start is None and self._energy.values is not None:
            self._energy_at_start = self._energy.values["LoadSensingEnergy"]
        self._last_tool = (truth["ToolX"], truth["ToolY"])
        if current is None or current[1].lever is None:
            self.path_error.add(truth["ToolX"], truth["ToolY"])
        elif current[1].settling and now >= current[0] + RELEASE_S:
            self._settling.setdefault(current[0], []).append(truth["ToolY"])

    def _command(self, now: float) -> dict[str, float]:
        vx, vy = self.velocity(now)
        current = self.segment(now)
        running = current is not None
        thumb = round(self.scenario.thumbwheel_pct) if running else 0
        manual = running and current[1].lever is not None
        return {"ToolVelocityX": vx, "ToolVelocityY": vy, "SlewRate": 0.0, "ShoulderThumbwheel": thumb,
                "Mode": OperatorMode.Manual if manual else OperatorMode.Coordinated, "DeadMan": DeadMan.Pressed}

    def _levers(self, now: float) -> dict[str, float]:
        current = self.segment(now)
        levers = dict.fromkeys(JOINT_LEVERS.values(), 0)
        if current is not None and current[1].lever is not None:
            joint, pct = current[1].lever
            levers[JOINT_LEVERS[joint]] = round(pct)
        return levers

    def _settings(self, now: float) -> dict[str, float]:
        return {"LoadMass": self.scenario.load_kg, "Strategy": self.scenario.strategy,
                "DeflectionCompensation": OnOff.On if self.scenario.deflection_compensation else OnOff.Off,
                "GainScheduling": OnOff.On if self.scenario.gain_scheduling else OnOff.Off,
                "ValveProgram": self.scenario.valve_program}

    def residual_oscillations_m(self) -> list[float]:
        """Per lever step: the RMS of the tool centre's height about its linear trend (the slow creep of the
        holding valves is not oscillation) over the rest after the release."""
        out = []
        for _, heights in sorted(self._settling.items()):
            if len(heights) > 2:
                y = np.asarray(heights)
                t = np.arange(len(y))
                out.append(float(np.std(y - np.polyval(np.polyfit(t, y, 1), t))))
        return out

    def metrics(self) -> dict[str, float]:
        nan = float("nan")
        if self.path_error is None or self._last_tool is None:
            return {"path_error_rms_m": nan, "path_error_max_m": nan, "end_error_m": nan}
        end_x, end_y = self.path_error.points[-1]
        out = {"path_error_rms_m": self.path_error.rms_m, "path_error_max_m": self.path_error.max_m,
               "end_error_m": math.hypot(self._last_tool[0] - end_x, self._last_tool[1] - end_y)}
        if self._energy_at_start is not None:  # what the task cost a load-sensing pump (Münzer §6.4.1)
            out["pump_energy_j"] = self._energy.values["LoadSensingEnergy"] - self._energy_at_start
        if self.scenario.steps is not None:
            residual = self.residual_oscillations_m()
            out["residual_oscillations_m"] = residual
            out["residual_oscillation_max_m"] = max(residual) if residual else nan
            out["residual_oscillation_mean_m"] = float(np.mean(residual)) if residual else nan
        return out
