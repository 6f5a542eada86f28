"""Every sender's active DTCs from DM1 of any length: the single frame, and BAM transfers of its PGN.

Fed the decoded frames of the machine bus (any order, any senders), it hands
back a sender's whole DTC list each time one of its DM1 messages is complete.
Used alike by the nodes (`runtime/diagnostics.listen_dm1`), `cranehil monitor`
and the readers of a recording. A transfer that breaks, or that carries no
valid DM1, is counted (`transport`, `malformed`), never raised.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import dm1
from .codec import Decoded
from .errors import ProtocolError
from .j1939 import GLOBAL_ADDRESS
from .transport import Reassembler


@dataclass
class Dm1Receiver:
    transport: Reassembler = field(default_factory=Reassembler)
    malformed: int = 0   # completed transfers of DM1 that do not read as one

    def feed(self, decoded: Decoded, now: float) -> tuple[int | None, list[dm1.Dtc]] | None:
        """(sender, its active DTCs) when `decoded` completes a DM1 message; None for any other frame."""
        if decoded.name == "DM1":
            dtc = dm1.dtc_of(decoded.values)
            return decoded.source, [] if dtc is None else [dtc]
        if decoded.destination != GLOBAL_ADDRESS or decoded.source is None:
            return None   # connection-mode traffic (RTS/CTS) to one node: not a broadcast
        if decoded.name == "TP_CM":
            self.transport.on_cm(decoded.source, decoded.values, now)
            return None
        if decoded.name != "TP_DT":
            return None
        done = self.transport.on_dt(decoded.source, decoded.values, now)
        if done is None or done[0] != dm1.PGN_DM1:
            return None
        try:
            return decoded.source, dm1.dtcs_of_payload(done[1])[1]
        except ProtocolError:
            self.malformed += 1
            return None
