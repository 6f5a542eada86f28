"""What `cranehil monitor` shows, as plain state over received frames: per message its sender, measured
cycle time against the DBC's, whether it has gone stale, and its last decoded signals; the bus load over the
last second; and the faults on the bus (every active DM1 trouble code per sender, single frame or BAM, and the
controller's and valves' fault bits, and the interface's own state from the driver's error frames).

Frames the DBC does not know, or that do not decode, are counted, never raised.
Time is the frames' own timestamps, so a replayed log monitors as it ran.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import can

from cranehil.dbc import dm1
from cranehil.dbc.busload import frame_bits
from cranehil.dbc.codec import Codec
from cranehil.dbc.dm1_receiver import Dm1Receiver
from cranehil.dbc.errors import ProtocolError, UnknownFrameError
from cranehil.runtime.can_errors import BusError, classify

STALE_CYCLES = 3.0
LOAD_WINDOW_S = 1.0


@dataclass
class MessageStats:
    name: str
    sender: str
    cycle_s: float | None
    count: int = 0
    last_s: float | None = None
    period_s: float | None = None   # smoothed measured period
    values: dict[str, float] = field(default_factory=dict)

    def stale(self, now: float) -> bool:
        return self.cycle_s is not None and self.last_s is not None and now - self.last_s > STALE_CYCLES * self.cycle_s


class BusMonitor:
    def __init__(self, codec: Codec):
        self.codec = codec
        self.messages: dict[str, MessageStats] = {}
        self.unknown = 0
        self.malformed = 0
        self.now = 0.0
        self._bits: deque[tuple[float, int]] = deque()
        self._bits_total = 0
        self.dtcs: dict[str, list[dm1.Dtc]] = {}   # sender → its active DTCs
        self.dm1 = Dm1Receiver()
        self.error_frames = 0
        self.controller: BusError | None = None   # what the last error frame said
        self._names = {addr: name for name, addr in codec.node_addresses.items()}

    def feed(self, msg: can.Message) -> None:
        t = msg.timestamp
        self.now = max(self.now, t)
        if msg.is_error_frame:   # the driver's word on the controller: its state, what went wrong
            self.error_frames += 1
            self.controller = classify(msg.arbitration_id, bytes(msg.data))
            return
        bits = frame_bits(msg.dlc, msg.is_extended_id)
        self._bits.append((t, bits))
        self._bits_total += bits
        while self._bits and self._bits[0][0] < self.now - LOAD_WINDOW_S:
            self._bits_total -= self._bits.popleft()[1]
        try:
            decoded = self.codec.decode(msg.arbitration_id, bytes(msg.data), msg.is_extended_id)
        except UnknownFrameError:
            self.unknown += 1
            return
        except ProtocolError:
            self.malformed += 1
            return
        spec = self.codec.message(decoded.name)
        sender = self._names.get(decoded.source, spec.senders[0] if spec.senders else "?")
        stats = self.messages.get(decoded.name)
        if stats is None:
            stats = self.messages[decoded.name] = MessageStats(decoded.name, sender, spec.cycle_time_s)
        if stats.last_s is not None and t > stats.last_s:
            dt = t - stats.last_s
            stats.period_s = dt if stats.period_s is None else stats.period_s + 0.2 * (dt - stats.period_s)
        stats.count += 1
        stats.last_s = t
        stats.values = decoded.values
        done = self.dm1.feed(decoded, t)
        if done is not None:
            self.dtcs[sender] = done[1]

    @property
    def load(self) -> float:
        """Fraction of the bitrate used over the last second."""
        return self._bits_total / (self.codec.bitrate * LOAD_WINDOW_S)

    def faults(self) -> list[str]:
        """Active faults: DM1 codes by sender, stale messages, fault bits set in status messages."""
        out = [f"{sender}: DM1 SPN {d.spn} FMI {d.fmi} (x{d.occurrences})"
               for sender, dtcs in sorted(self.dtcs.items()) for d in dtcs]
        for stats in sorted(self.messages.values(), key=lambda s: s.name):
            if stats.stale(self.now):
                out.append(f"{stats.sender}: {stats.name} stale ({self.now - stats.last_s:.2f} s old)")
            out += [f"{stats.sender}: {stats.name}.{k}" for k, v in stats.values.items()
                    if k.startswith("Fault") and v]
        if self.malformed:
            out.append(f"{self.malformed} malformed frames")
        if self.controller is not None:
            out.append(f"interface {self.controller.describe()} ({self.error_frames} error frames)")
        broken = self.dm1.transport.broken + self.dm1.transport.aborted + self.dm1.malformed
        if broken:
            out.append(f"{broken} multi-packet transfers broken or aborted")
        return out

    def render(self, max_signals: int = 6) -> str:
        lines = [f"{self.codec.bus} bus: load {100 * self.load:5.1f} % of {self.codec.bitrate // 1000} kbit/s, "
                 f"{len(self.messages)} messages, {self.unknown} unknown frames, t = {self.now:.2f} s"]
        by_sender: dict[str, list[MessageStats]] = {}
        for stats in self.messages.values():
            by_sender.setdefault(stats.sender, []).append(stats)
        for sender in sorted(by_sender):
            lines.append(f"[{sender}]")
            for s in sorted(by_sender[sender], key=lambda m: m.name):
                cycle = f"{1e3 * s.period_s:6.1f}/{1e3 * s.cycle_s:g} ms" if s.period_s and s.cycle_s else \
                    f"{'':>6s} {'event':>6s}"
                flag = " STALE" if s.stale(self.now) else ""
                shown = ", ".join(f"{k}={v:.4g}" for k, v in list(s.values.items())[:max_signals]
                                  if k not in ("Counter", "Checksum", "source"))
                lines.append(f"  {s.name:28s} {cycle:>16s} n={s.count:<6d}{flag} {shown}")
        faults = self.faults()
        lines.append("faults: " + ("none" if not faults else ""))
        lines += [f"  {f}" for f in faults]
        return "\n".join(lines)
