"""Renders the protocol reference (messages, signals, units, cycle times) from the DBCs.

The rendered Markdown is committed as `dbc/PROTOCOL.md`; a test regenerates it
and fails when the DBC and the reference disagree.
"""

from __future__ import annotations

from . import DBC_DIR
from .busload import bus_load
from .codec import Codec, MessageSpec

REFERENCE_PATH = DBC_DIR / "PROTOCOL.md"


def _ident(codec: Codec, spec: MessageSpec) -> str:
    if spec.is_extended:
        return f"PGN 0x{spec.key:05X}, prio {spec.priority}"
    return f"ID 0x{spec.key:03X}"


def _timing(spec: MessageSpec) -> str:
    if spec.cycle_time_s:
        return f"every {spec.cycle_time_s * 1000:g} ms"
    if spec.min_interval_s:
        return f"on event, >= {spec.min_interval_s * 1000:g} ms apart"
    return "on event"


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def render_bus(codec: Codec, title: str) -> list[str]:
    report = bus_load(codec)
    program, worst = report.worst
    out = [f"## {title}", "", f"{codec.bitrate / 1000:g} kbit/s; worst-case cyclic load {100 * worst:.1f} % "
           f"(valves in the {program} program).", ""]
    for spec in sorted(codec.messages.values(), key=lambda s: s.key):
        senders = ", ".join(spec.senders)
        extra = f"; only with the {spec.program} program" if spec.program != "Any" else ""
        out += [f"### {spec.name}", "", f"{_ident(codec, spec)}, {spec.length} bytes, {_timing(spec)}{extra}; "
                f"sent by {senders}.", "", spec.comment, "",
                "| signal | bits | scale | offset | range | unit | values | description |",
                "|---|---|---|---|---|---|---|---|"]
        for s in sorted(spec.signals, key=lambda s: s.start):
            bits = f"{s.start}+{s.length}" + (" float" if s.is_float else (" signed" if s.signed else ""))
            if s.mux_ids is not None:
                bits += f" (ParamId {','.join(str(i) for i in sorted(s.mux_ids))})"
            values = ", ".join(f"{k} {v}" for k, v in sorted(s.choices.items()))
            out.append(f"| {s.name} | {bits} | {_fmt(s.scale)} | {_fmt(s.offset)} | {_fmt(s.minimum)} .. "
                       f"{_fmt(s.maximum)} | {s.unit} | {values} | {s.comment} |")
        out.append("")
    return out


def render_reference(machine: Codec, rig: Codec) -> str:
    lines = ["# cranehil protocol reference", "",
             "Generated from `crane.dbc` and `rig.dbc` by `cranehil protocol doc`; do not edit by hand.", "",
             "Commands and parameter messages carry a 4-bit rolling counter (`Counter`) and a CRC-8 SAE J1850",
             "checksum (`Checksum`) over the PGN (3 bytes, little-endian) and the other data bytes.",
             "Unused bits are sent as 1. J1939 frames are matched by PGN; the source address identifies the sender.",
             ""]
    lines += render_bus(machine, "Machine bus (crane.dbc)")
    lines += render_bus(rig, "Rig I/O bus (rig.dbc)")
    return "\n".join(lines).rstrip() + "\n"
