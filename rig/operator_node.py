"""The scenario's operator: plays the scenario's velocity script on the machine bus and judges the result.

Sends the operator command (tool-centre velocity, coordinated mode, dead-man
pressed) and the settings (load mass, strategy), and reads the plant truth from
the rig bus to measure the path error while the script runs. The reference
path is anchored at the true tool centre when the run starts: with a load the
crane sags below the nominal start point, and the path is about shape.
"""

from __future__ import annotations

from cranehil.dbc.codec import Codec
from cranehil.runtime.node import Node

from .path_metrics import PathError
from .scenario import Scenario

MODE_COORDINATED = 2
DEADMAN_RELEASED, DEADMAN_PRESSED = 0, 1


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
        self._truth = self.subscribe("rig", "PlantTool")
        self.every("machine", "OperatorCommand", self._command)
        self.every("machine", "OperatorSettings", self._settings)

    def velocity(self, now: float) -> tuple[float, float]:
        for start, end, seg in self._schedule:
            if start <= now + 1e-9 < end:
                return seg.vx_m_s, seg.vy_m_s
        return 0.0, 0.0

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
        if now >= self.scenario.lead_in_s:
            self.path_error.add(truth["ToolX"], truth["ToolY"])

    def _command(self, now: float) -> dict[str, float]:
        vx, vy = self.velocity(now)
        running = self.scenario.lead_in_s <= now < self.script_end_s
        thumb = round(self.scenario.thumbwheel_pct) if running else 0
        return {"ToolVelocityX": vx, "ToolVelocityY": vy, "SlewRate": 0.0, "ShoulderThumbwheel": thumb,
                "Mode": MODE_COORDINATED, "DeadMan": DEADMAN_PRESSED}

    def _settings(self, now: float) -> dict[str, float]:
        return {"LoadMass": self.scenario.load_kg, "Strategy": self.scenario.strategy,
                "DeflectionCompensation": int(self.scenario.deflection_compensation),
                "GainScheduling": 0, "ValveProgram": self.scenario.valve_program}

    def metrics(self) -> dict[str, float]:
        if self.path_error is None:
            return {"path_error_rms_m": float("nan"), "path_error_max_m": float("nan")}
        return {"path_error_rms_m": self.path_error.rms_m, "path_error_max_m": self.path_error.max_m}
