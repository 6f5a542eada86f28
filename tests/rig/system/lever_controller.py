"""A team's own controller as a Python class (the scenario key `controller_node`): the levers straight to the valves'
flow commands, nothing more. Made as cranehil's controller is: the crane's data sheet, the codecs, the
[controller] keys (here `lever_gain`)."""

from __future__ import annotations

from cranehil.dbc.codec import Codec
from cranehil.dbc.vocabulary import JOINT_LEVERS, FailSafeMode, ValveState
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.runtime.node import Node


class LeverController(Node):
    def __init__(self, crane: CraneSpec, codecs: dict[str, Codec], lever_gain: float = 1.0):
        super().__init__("Controller", codecs, codecs["machine"].node_addresses["Controller"])
        self.gain = lever_gain
        self.levers = self.subscribe("machine", "OperatorLevers", check_sequence=True)
        for joint in JOINTS:
            self.every("machine", f"AuxValveCommand_{crane.joint(joint).valve_number}", self._command(joint))

    def _command(self, joint: str):
        def produce(now: float) -> dict[str, float]:
            levers = None if self.levers.is_stale(now) else self.levers.values
            pct = min(abs(levers[JOINT_LEVERS[joint]]) * self.gain, 100.0) if levers else 0.0
            state = (ValveState.Blocked if not pct else ValveState.Extend if levers[JOINT_LEVERS[joint]] > 0
                     else ValveState.Retract)
            return {"PortFlowCommand": pct, "PortFlowCommandExt": pct, "ValveState": state,
                    "FailSafeMode": FailSafeMode.Block}
        return produce


class Misnamed(LeverController):
    def __init__(self, crane: CraneSpec, codecs: dict[str, Codec], **options: float):
        super().__init__(crane, codecs, **options)
        self.name = "MyController"
