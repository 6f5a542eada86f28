"""A babbling node: while its fault lasts it floods the bus with one identifier at a rate, as a node whose
software hangs in its transmit loop does. The frames carry the identifier of the DBC message it targets (from
that message's sender) and all-ones data, which no checksum or counter accepts."""

from __future__ import annotations

import can

from cranehil.dbc.codec import Codec
from cranehil.runtime.node import Node

from .spec import Fault


class BabblerNode(Node):
    period_s = 0.01

    def __init__(self, faults: list[Fault], codecs: dict[str, Codec]):
        super().__init__("Babbler", {"machine": codecs["machine"]})
        machine = codecs["machine"]
        self.floods = [(f, machine.message(f.target)) for f in faults if f.kind == "babbling"]
        self._ids = {f.index: machine.arbitration_id(spec, spec.default_source) for f, spec in self.floods}
        self._owed: dict[int, float] = {}

    def hears(self, bus: str, is_extended: bool, arbitration_id: int) -> bool:
        return False

    def step(self, now: float) -> None:
        for fault, spec in self.floods:
            if not fault.active(now):
                continue
            owed = self._owed.get(fault.index, 0.0) + fault.params["frames_per_s"] * self.period_s
            count = int(owed)
            self._owed[fault.index] = owed - count
            for _ in range(count):
                self.send_frame("machine", can.Message(timestamp=now, arbitration_id=self._ids[fault.index],
                                                       is_extended_id=spec.is_extended,
                                                       data=b"\xff" * spec.length))
