"""The test bench's eyes: what the controller and the valves say on the machine bus, and where the tool is.

A rig node that sends nothing. Every tick it samples the controller's mode and
fault flags (None while its status is stale), each valve's mode (None while
its status is stale: the valve is lost) and the true tool centre from the rig
bus (a recording without the rig's truth channels, a real crane's, is observed
without it: `truth=False`, every tick from the start, the tool unknown); every DTC of every DM1
(a single frame, or a BAM transfer of many) is kept with its time and sender. `verdicts` judges a scenario's
expectations from these.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cranehil.dbc import dm1
from cranehil.dbc.codec import Codec
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.runtime.diagnostics import listen_dm1
from cranehil.runtime.frame import AnyFrame
from cranehil.runtime.node import Node

CONTROLLER_FAULT_FLAGS = ("FaultSensorStale", "FaultSensorImplausible", "FaultValve", "FaultOperatorLost",
                          "FaultHydraulic")


@dataclass
class Observations:
    times: list[float] = field(default_factory=list)
    controller_mode: list[int | None] = field(default_factory=list)
    controller_faulted: list[bool | None] = field(default_factory=list)   # None: its status is stale
    valve_modes: dict[str, list[int | None]] = field(default_factory=lambda: {j: [] for j in JOINTS})
    tool: list[tuple[float, float]] = field(default_factory=list)
    dm1: list[tuple[float, int | None, int, int]] = field(default_factory=list)   # (t, source, SPN, FMI)
    truth: bool = True   # False: the tool centre was not observed (NaN), the checks that need it are not judged


class ObserverNode(Node):
    period_s = 0.01

    def __init__(self, crane: CraneSpec, codecs: dict[str, Codec], truth: bool = True):
        super().__init__("Observer", codecs)
        self.seen = Observations(truth=truth)
        self._status = self.subscribe("machine", "ControllerStatus")
        self._valves = {j: self.subscribe("machine", f"ValveStatus_{crane.joint(j).valve_number}") for j in JOINTS}
        self._tool = self.subscribe("rig", "PlantTool")
        self.dm1 = listen_dm1(self, self._on_dm1)

    def _on_dm1(self, source: int | None, dtcs: list[dm1.Dtc], now: float) -> None:
        self.seen.dm1.extend((now, source, dtc.spn, dtc.fmi) for dtc in dtcs)

    def send_frame(self, bus: str, msg: AnyFrame) -> bool:   # an observer never sends
        raise RuntimeError("the observer sends nothing")

    def step(self, now: float) -> None:
        tool = self._tool.values
        seen = self.seen
        if tool is None and seen.truth:
            return
        seen.times.append(now)
        seen.tool.append((tool["ToolX"], tool["ToolY"]) if tool is not None else (math.nan, math.nan))
        status = None if self._status.is_stale(now) else self._status.values
        seen.controller_mode.append(None if status is None else int(status["Mode"]))
        seen.controller_faulted.append(None if status is None else any(int(status[k]) for k in CONTROLLER_FAULT_FLAGS))
        for j, sub in self._valves.items():
            seen.valve_modes[j].append(None if sub.is_stale(now) else int(sub.values["Mode"]))
