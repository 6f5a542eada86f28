"""Worst-case bus load of the cyclic traffic that a DBC declares.

Frame length in bits with worst-case bit stuffing (Davis et al., 2007), plus the
3-bit interframe space: extended frames 8n + 67 + floor((54 + 8n - 1) / 4),
standard frames 8n + 47 + floor((34 + 8n - 1) / 4), for n data bytes. Cyclic
messages count at 1 / cycle time. Messages tied to one valve program (attribute
`ValveProgram`) are exclusive, so the load is reported per program and the
figure that counts is the worst program. Spontaneous messages are listed with
their minimum repetition interval (`GenMsgDelayTime`) as burst capacity only.
"""

from __future__ import annotations

from dataclasses import dataclass

from .codec import Codec, MessageSpec

INTERFRAME_BITS = 3


def frame_bits(data_bytes: int, extended: bool) -> int:
    """Worst-case bits on the wire for one classical CAN data frame."""
    if extended:
        return 8 * data_bytes + 67 + (54 + 8 * data_bytes - 1) // 4 + INTERFRAME_BITS
    return 8 * data_bytes + 47 + (34 + 8 * data_bytes - 1) // 4 + INTERFRAME_BITS


@dataclass(frozen=True)
class MessageLoad:
    name: str
    program: str
    bits_per_frame: int
    frames_per_s: float

    @property
    def bits_per_s(self) -> float:
        return self.bits_per_frame * self.frames_per_s


@dataclass(frozen=True)
class BusLoad:
    bus: str
    bitrate: int
    messages: list[MessageLoad]
    programs: list[str]

    def load(self, program: str) -> float:
        """Fraction of the bitrate used by the cyclic traffic when valves run `program`."""
        bits = sum(m.bits_per_s for m in self.messages if m.program in ("Any", program))
        return bits / self.bitrate

    @property
    def worst(self) -> tuple[str, float]:
        return max(((p, self.load(p)) for p in self.programs), key=lambda pl: pl[1])


def _frames_per_s(spec: MessageSpec) -> float:
    return 1.0 / spec.cycle_time_s if spec.cycle_time_s else 0.0


def bus_load(codec: Codec) -> BusLoad:
    loads = [
        MessageLoad(s.name, s.program, frame_bits(s.length, s.is_extended), _frames_per_s(s))
        for s in codec.messages.values()
        if s.cycle_time_s
    ]
    programs = sorted({m.program for m in loads if m.program != "Any"}) or ["Any"]
    return BusLoad(codec.bus, codec.bitrate, loads, programs)


def format_report(report: BusLoad) -> str:
    lines = [f"{report.bus} bus at {report.bitrate / 1000:g} kbit/s (worst-case stuffing)"]
    for program in report.programs:
        lines.append(f"  valves in {program} program: {100 * report.load(program):5.1f} %")
    program, load = report.worst
    lines.append(f"  worst: {100 * load:.1f} % ({program})")
    top = sorted(report.messages, key=lambda m: -m.bits_per_s)[:8]
    lines.append("  largest contributors:")
    for m in top:
        lines.append(f"    {m.name:32s} {m.frames_per_s:6.1f} frames/s  {100 * m.bits_per_s / report.bitrate:5.2f} %")
    return "\n".join(lines)
