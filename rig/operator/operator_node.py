"""The scenario's operator: plays the scenario's script on the machine bus and judges the result.

Sends the operator command (tool-centre velocity in coordinated mode, or the
levers in manual mode, dead-man pressed) and the settings (load mass,
strategy, deflection compensation, gain scheduling, valve program), and reads
the plant truth from the rig bus to measure while the script runs: the path
error during coordinated motion, the tracking error against the reference
trajectory its own commands make, each leg's direction, heading and progress
and, at the end, how far the tool centre is from the path's last point, and
the energy a load-sensing pump would have delivered; and after every lever
step of a step scenario the residual oscillation of the tool centre's height.
The reference path is anchored at the true tool centre when the run starts:
with a load the crane sags below the nominal start point, and the path is
about shape.
"""

from __future__ import annotations

import math

import numpy as np

from cranehil.dbc.codec import Codec
from cranehil.dbc.vocabulary import JOINT_LEVERS, DeadMan, OnOff, OperatorMode
from cranehil.gateway.setpoint import MAX_ACCEL_M_S2
from cranehil.model.structure import estimate_hz
from cranehil.rig.scenario import Scenario
from cranehil.runtime.node import Node

from .path_metrics import ErrorStats, LegCheck, PathError, ReferenceTrajectory, leg_metrics
from .script import Running, Script

RELEASE_S = 1.0  # the lever's ramp-down after a step; the residual oscillation is measured after it


class OperatorNode(Node):
    period_s = 0.01

    def __init__(self, scenario: Scenario, codecs: dict[str, Codec]):
        super().__init__("Operator", codecs, codecs["machine"].node_addresses["Operator"])
        self.scenario = scenario
        self.path_error: PathError | None = None
        self.script: Script | None = None
        self.reference: ReferenceTrajectory | None = None
        self.tracking = ErrorStats()
        self.legs: list[LegCheck] = []
        self.running: Running | None = None
        self._sent = (0.0, 0.0)   # the tool-centre velocity last commanded (m/s)
        self._last_tool: tuple[float, float] | None = None
        self._settling: dict[float, list[float]] = {}   # rest start → tool-centre heights
        self._truth = self.subscribe("rig", "PlantTool")
        self._joints = self.subscribe("rig", "PlantJoints")
        self._energy = self.subscribe("rig", "PlantEnergy")
        self._energy_at_start: float | None = None
        self.every("machine", "OperatorCommand", self._command)
        self.every("machine", "OperatorSettings", self._settings)
        if any(seg.lever is not None for seg in scenario.segments):   # [steps] or [[levers]]
            self.every("machine", "OperatorLevers", self._levers)

    @property
    def done(self) -> bool:
        if self.scenario.operator == "seek":
            finished = self.script is not None and self.script.finished_s is not None
            return finished and self.now >= self.script.finished_s + self.scenario.settle_s - 1e-9
        return self.now >= self.scenario.duration_s - 1e-9

    def step(self, now: float) -> None:
        truth = self._truth.values
        if truth is None:
            return
        tool = (truth["ToolX"], truth["ToolY"])
        if self.script is None:  # the path starts where the (sagging) tool centre really is
            self.script = Script(self.scenario, tool)
            self.path_error = PathError(points=self.script.corners)
            self.reference = ReferenceTrajectory(*tool, self.scenario.controller.get("max_accel_m_s2",
                                                                                     MAX_ACCEL_M_S2))
        previous, self.running = self.running, self.script.update(now, tool)
        if now < self.scenario.lead_in_s:
            return
        if self._energy_at_start is None and self._energy.values is not None:
            self._energy_at_start = self._energy.values["LoadSensingEnergy"]
        self._last_tool = tool
        current = self.running
        if current is None or current.segment.lever is None:
            self.path_error.add_point(*tool)
            self._track(previous, current, tool)
        elif current.segment.settling and now >= current.start_s + RELEASE_S:
            self._settling.setdefault(current.start_s, []).append(tool[1])

    def _track(self, previous: Running | None, current: Running | None, tool: tuple[float, float]) -> None:
        """The tracking error against the reference trajectory and the legs' direction and progress."""
        if previous is not None and previous.segment.lever is not None:
            self.reference.move_to(*tool)
        if current is not None and current.segment.leg is not None and previous is not current:
            seg = current.segment
            speed = math.hypot(seg.vx_m_s, seg.vy_m_s)
            self.legs.append(LegCheck(tool, (seg.vx_m_s / speed, seg.vy_m_s / speed), speed * seg.duration_s))
            if self.reference.vx == 0.0 and self.reference.vy == 0.0:
                self.reference.start_motion(speed, self._natural_frequency_hz())
        rx, ry = self.reference.advance(*self._sent, self.period_s)
        self.tracking.add(math.hypot(tool[0] - rx, tool[1] - ry))
        if self.legs:
            self.legs[-1].add(*tool)

    def _natural_frequency_hz(self) -> float:
        """The nominal crane's lowest natural frequency (Münzer §2.5) at the true pose and load."""
        q = self._joints.values
        if q is None:
            return 1.0
        crane = self.scenario.crane
        return estimate_hz(crane, crane.structure, q["ShoulderAngle"], q["ElbowAngle"], q["ExtensionLength"],
                           self.scenario.load_kg)[0]

    def _command(self, now: float) -> dict[str, float]:
        current = self.running
        vx, vy = (current.segment.vx_m_s, current.segment.vy_m_s) if current is not None else (0.0, 0.0)
        manual = current is not None and current.segment.lever is not None
        self._sent = (0.0, 0.0) if manual else (vx, vy)
        thumb = round(self.scenario.thumbwheel_pct) if current is not None else 0
        return {"ToolVelocityX": vx, "ToolVelocityY": vy, "SlewRate": 0.0, "ShoulderThumbwheel": thumb,
                "Mode": OperatorMode.Manual if manual else OperatorMode.Coordinated,
                "DeadMan": DeadMan.Released if self.scenario.deadman_released(now) else DeadMan.Pressed}

    def _levers(self, now: float) -> dict[str, float]:
        current = self.running
        levers = dict.fromkeys(JOINT_LEVERS.values(), 0)
        if current is not None and current.segment.lever is not None:
            for joint, pct in current.segment.lever:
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
               "end_error_m": math.hypot(self._last_tool[0] - end_x, self._last_tool[1] - end_y),
               "tracking_error_rms_m": self.tracking.rms_m, "tracking_error_max_m": self.tracking.max_m,
               **leg_metrics(self.legs)}
        if self._energy_at_start is not None:  # what the task cost a load-sensing pump (Münzer §6.4.1)
            out["pump_energy_j"] = self._energy.values["LoadSensingEnergy"] - self._energy_at_start
        if self.scenario.steps is not None:
            residual = self.residual_oscillations_m()
            out["residual_oscillations_m"] = residual
            out["residual_oscillation_max_m"] = max(residual) if residual else nan
            out["residual_oscillation_mean_m"] = float(np.mean(residual)) if residual else nan
        return out
