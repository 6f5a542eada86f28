"""DM1 for any node: sent once a second, and at once when the set of active DTCs changes (J1939-73), as a
single frame with none or one DTC active and by BAM with more; and every other node's DM1 received.

A BAM transfer's TP.DT packets go out one per step, each at least the DBC's
GenMsgDelayTime of TP_DT (50 ms) after the last, one transfer at a time: a
change of the DTCs during one is sent once it has finished.
"""

from __future__ import annotations

from collections.abc import Callable

from cranehil.dbc import dm1, transport
from cranehil.dbc.codec import Decoded
from cranehil.dbc.dm1_receiver import Dm1Receiver
from cranehil.dbc.vocabulary import Fmi

from .node import Node

EPS_S = 1e-9


class Dm1Reporter:
    def __init__(self, node: Node, active: Callable[[], list[dm1.Dtc]]):
        self.node = node
        self.active = active
        self._last: tuple[tuple[int, int], ...] = ()
        self._packets: list[bytes] = []   # of the BAM transfer under way, still to send
        self._sequence = 0                # the number of the last packet sent
        self._next_packet_s = 0.0
        self._interval_s = node.codecs["machine"].message("TP_DT").min_interval_s
        node.every("machine", "DM1", self._cyclic)

    def _cyclic(self, now: float) -> dict[str, int] | None:
        """The single frame's values, or None once a BAM transfer carries the DTCs (or one is under way)."""
        if self._packets:
            return None
        dtcs = self.active()
        self._last = tuple((d.spn, d.fmi) for d in dtcs)
        values = dm1.dm1_values(dtcs, amber=bool(dtcs))
        if len(dtcs) <= dm1.SINGLE_FRAME_DTCS:
            return values
        message = dm1.payload(dtcs, values)
        self.node.send("machine", "TP_CM", transport.bam_values(dm1.PGN_DM1, message))
        self._packets = transport.packets(message)
        self._sequence = 0
        self._next_packet_s = now + self._interval_s
        return None

    def update(self) -> None:
        """Call after each step: sends the next packet of a transfer when due, DM1 now if the DTCs changed."""
        now = self.node.now
        if self._packets:
            if now + EPS_S >= self._next_packet_s:
                self._sequence += 1
                self.node.send("machine", "TP_DT", transport.dt_values(self._sequence, self._packets.pop(0)))
                self._next_packet_s = now + self._interval_s
            return
        dtcs = self.active()
        if tuple((d.spn, d.fmi) for d in dtcs) != self._last:
            values = self._cyclic(now)
            if values is not None:
                self.node.send("machine", "DM1", values)


def network_dtcs(node: Node) -> list[dm1.Dtc]:
    """SPN 639 for the node's own interface on the machine bus: bus-off (FMI 14) until the driver reports its
    restart, and frames the interface refused within the last second (FMI 9, with how many so far)."""
    out = []
    error = node.bus_errors.get("machine")
    if error is not None and error.state == "bus-off":
        out.append(dm1.Dtc(dm1.SPN_NETWORK, Fmi.SpecialInstructions))
    if node.tx_failed_recently(node.now):
        out.append(dm1.Dtc(dm1.SPN_NETWORK, Fmi.AbnormalUpdateRate, sum(node.tx_failed.values())))
    return out


def listen_dm1(node: Node, handler: Callable[[int | None, list[dm1.Dtc], float], None]) -> Dm1Receiver:
    """Subscribe `node` to every DM1 on the machine bus, of any length: `handler(sender, dtcs, now)` with the
    sender's whole list of active DTCs each time one of its DM1 messages is complete."""
    receiver = Dm1Receiver()

    def feed(decoded: Decoded, now: float) -> None:
        done = receiver.feed(decoded, now)
        if done is not None:
            handler(*done, now)

    for name in ("DM1", "TP_CM", "TP_DT"):
        node.subscribe("machine", name, handler=feed)
    return receiver
