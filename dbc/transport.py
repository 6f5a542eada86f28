"""The J1939-21 transport protocol for broadcast messages longer than a frame: BAM out, reassembly in.

A sender announces the message with TP.CM BAM (its size, packet count and
PGN, to the global address) and sends it as TP.DT packets of seven bytes,
numbered from 1, the last padded with 0xFF, at least the DBC's
GenMsgDelayTime of TP_DT (50 ms) apart and at most 200 ms. A receiver keeps
one transfer per sender; a packet out of sequence, a gap longer than T1
(750 ms), a new announcement before the last one completed or an Abort end
the transfer unfinished, and it is counted (`Reassembler.broken`, `aborted`),
never raised. Connection-mode transfers (RTS/CTS) are not used on this bus:
no node is sent a multi-packet message, so a node ignores them (counted as
`connection_mode`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .vocabulary import TpControl

PACKET_BYTES = 7
MAX_MESSAGE_BYTES = 255 * PACKET_BYTES   # 1785: 255 packets
T1_S = 0.75                              # a receiver gives a transfer up after this long without a packet


def packets(message: bytes) -> list[bytes]:
    """The TP.DT packets' seven data bytes each, the last one padded with 0xFF."""
    if not 8 < len(message) <= MAX_MESSAGE_BYTES:
        raise ValueError(f"a multi-packet message is 9..{MAX_MESSAGE_BYTES} bytes, got {len(message)}")
    count = math.ceil(len(message) / PACKET_BYTES)
    padded = message.ljust(count * PACKET_BYTES, b"\xff")
    return [padded[i:i + PACKET_BYTES] for i in range(0, len(padded), PACKET_BYTES)]


def bam_values(pgn: int, message: bytes) -> dict[str, int]:
    """TP.CM BAM's signals announcing `message` of `pgn`."""
    return {"ControlByte": TpControl.BAM, "BamMessageSize": len(message),
            "BamPackets": math.ceil(len(message) / PACKET_BYTES), "TransferredPgn": pgn}


def dt_values(sequence: int, data: bytes) -> dict[str, int]:
    """TP.DT's signals for packet `sequence` (from 1) carrying `data` (seven bytes)."""
    return {"SequenceNumber": sequence, **{f"PacketByte{i}": byte for i, byte in enumerate(data, 1)}}


def dt_bytes(values: dict[str, float]) -> bytes:
    """The seven data bytes of a decoded TP.DT."""
    return bytes(int(values[f"PacketByte{i}"]) for i in range(1, PACKET_BYTES + 1))


@dataclass
class _Transfer:
    pgn: int
    size: int
    count: int
    last_s: float
    data: bytearray = field(default_factory=bytearray)


@dataclass
class Reassembler:
    """Broadcast transfers put back together, one per sender address."""

    completed: int = 0
    broken: int = 0            # ended unfinished: out of sequence, timed out, announced anew, malformed
    aborted: int = 0           # ended by the sender's Abort
    connection_mode: int = 0   # RTS/CTS traffic, not taken
    _open: dict[int, _Transfer] = field(default_factory=dict)

    def on_cm(self, source: int, values: dict[str, float], now: float) -> None:
        """A TP.CM frame from `source` (decoded by the DBC)."""
        control = int(values["ControlByte"])
        if control == TpControl.Abort:
            if self._open.pop(source, None) is not None:
                self.aborted += 1
            return
        if control != TpControl.BAM:
            self.connection_mode += 1
            return
        if self._open.pop(source, None) is not None:
            self.broken += 1
        size, count = int(values["BamMessageSize"]), int(values["BamPackets"])
        if not 8 < size <= MAX_MESSAGE_BYTES or count != math.ceil(size / PACKET_BYTES):
            self.broken += 1
            return
        self._open[source] = _Transfer(int(values["TransferredPgn"]), size, count, now)

    def on_dt(self, source: int, values: dict[str, float], now: float) -> tuple[int, bytes] | None:
        """A TP.DT frame from `source`; the transfer's (PGN, message) when this packet completes it."""
        transfer = self._open.get(source)
        if transfer is None:
            return None   # a packet of a transfer not announced (or already given up) to us
        expected = len(transfer.data) // PACKET_BYTES + 1
        if int(values["SequenceNumber"]) != expected or now - transfer.last_s > T1_S:
            del self._open[source]
            self.broken += 1
            return None
        transfer.data += dt_bytes(values)
        transfer.last_s = now
        if expected < transfer.count:
            return None
        del self._open[source]
        self.completed += 1
        return transfer.pgn, bytes(transfer.data[:transfer.size])

    def expire(self, now: float) -> None:
        """Give up the transfers that have waited longer than T1 for their next packet."""
        for source in [s for s, t in self._open.items() if now - t.last_s > T1_S]:
            del self._open[source]
            self.broken += 1
