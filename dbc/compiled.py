"""Per-message encoder and decoder functions generated from the DBC layout.

Each message becomes two small straight-line Python functions (one shift, mask
and scale per signal, integer range checks, the checksum with the PGN's CRC
state precomputed), built once, when the codec first encodes or decodes that
message. This is what makes the
codec cheaper per frame than a generic loop over signal objects. The generated
source is kept on the function (`__source__`) for inspection.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import TYPE_CHECKING

from .checksum import CRC8_TABLE, crc8_j1850
from .errors import ChecksumError, EncodeError, FrameLengthError, SignalRangeError

if TYPE_CHECKING:
    from .codec import MessageSpec, SignalSpec

_FLOAT = struct.Struct("<f")


def raw_bounds(s: SignalSpec) -> tuple[int, int]:
    """Raw integer range that maps into the signal's [minimum, maximum]."""
    eps = 1e-6
    lo = math.ceil((s.minimum - s.offset) / s.scale - eps)
    hi = math.floor((s.maximum - s.offset) / s.scale + eps)
    return max(lo, s.raw_min), min(hi, s.raw_max)


def _crc_prefix(key: int) -> int:
    """CRC register after the three PGN bytes (before the final XOR)."""
    return crc8_j1850(key.to_bytes(3, "little")) ^ 0xFF


def _is_identity(s: SignalSpec) -> bool:
    return s.scale == 1.0 and s.offset == 0.0


def _decode_lines(s: SignalSpec, i: int, indent: str) -> list[str]:
    out = [f"{indent}r = (b >> {s.start}) & {s.mask}"]
    if s.is_float:
        out += [f"{indent}v = _funpack(r.to_bytes(4, 'little'))[0]",
                f"{indent}if not ({s.minimum!r} <= v <= {s.maximum!r}): _range({s.name!r}, v, {i})"]
    else:
        if s.signed:
            out.append(f"{indent}if r >= {1 << (s.length - 1)}: r -= {1 << s.length}")
        lo, hi = raw_bounds(s)
        value = "r" if _is_identity(s) else f"r * {s.scale!r} + {s.offset!r}"
        out += [f"{indent}if r < {lo} or r > {hi}: _range({s.name!r}, {value}, {i})", f"{indent}v = {value}"]
    out.append(f"{indent}out[{s.name!r}] = v")
    return out


def _encode_lines(s: SignalSpec, i: int, indent: str) -> list[str]:
    out = [f"{indent}try:", f"{indent}    v = values[{s.name!r}]", f"{indent}except KeyError:",
           f"{indent}    _missing({s.name!r})"]
    if s.is_float:
        out += [f"{indent}if not ({s.minimum!r} <= v <= {s.maximum!r}): _range({s.name!r}, v, {i})",
                f"{indent}r = int.from_bytes(_fpack(v), 'little')"]
    else:
        lo, hi = raw_bounds(s)
        expr = "v" if _is_identity(s) else f"(v - {s.offset!r}) / {s.scale!r}"
        out += [f"{indent}try:", f"{indent}    r = round({expr})",
                f"{indent}except (ValueError, OverflowError, TypeError):", f"{indent}    _range({s.name!r}, v, {i})",
                f"{indent}if r < {lo} or r > {hi}: _range({s.name!r}, v, {i})"]
        if s.signed:
            out.append(f"{indent}r &= {s.mask}")
    out.append(f"{indent}b |= r << {s.start}")
    return out


def _groups(spec: MessageSpec) -> tuple[list[SignalSpec], dict[int, list[SignalSpec]]]:
    plain = [s for s in spec.signals if (s.mux_ids is None and not s.is_multiplexer and s.name != "Checksum")
             or (s.name == "Checksum" and spec.checksum_byte is None)]
    by_mux: dict[int, list[SignalSpec]] = {}
    for s in spec.signals:
        for m in s.mux_ids or ():
            by_mux.setdefault(m, []).append(s)
    return plain, by_mux


def _fill(spec: MessageSpec, signals: list[SignalSpec]) -> int:
    bits = (1 << (8 * spec.length)) - 1
    for s in signals:
        bits &= ~(s.mask << s.start)
    return bits


def _build(name: str, lines: list[str], env: dict) -> Callable:
    source = "\n".join(lines) + "\n"
    exec(compile(source, f"<cranehil codec: {name}>", "exec"), env)
    fn = env["_fn"]
    fn.__source__ = source
    return fn


def _errors(spec: MessageSpec):
    signals = spec.signals

    def _range(sig: str, value: float, i: int) -> None:
        raise SignalRangeError(spec.name, sig, value, signals[i].minimum, signals[i].maximum)

    def _missing(sig: str) -> None:
        raise EncodeError(spec.name, f"signal {sig} missing")

    def _mux_range(value: float) -> None:
        raise SignalRangeError(spec.name, spec.multiplexer.name, value, min(spec.mux_values), max(spec.mux_values))

    return _range, _missing, _mux_range


def build_decoder(spec: MessageSpec) -> Callable[[bytes], dict[str, float]]:
    plain, by_mux = _groups(spec)
    index = {s.name: i for i, s in enumerate(spec.signals)}
    _range, _, _mux_range = _errors(spec)
    lines = ["def _fn(data):",
             f"    if len(data) != {spec.length}: raise _length({spec.name!r}, {spec.length}, len(data))"]
    cb = spec.checksum_byte
    if cb is not None:
        lines += [f"    c = {_crc_prefix(spec.key)}"]
        lines += [f"    c = _table[c ^ data[{i}]]" for i in range(spec.length) if i != cb]
        lines += ["    c ^= 255", f"    if data[{cb}] != c: raise _checksum({spec.name!r}, c, data[{cb}])"]
    lines += ["    b = int.from_bytes(data, 'little')", "    out = {}"]
    if spec.multiplexer is not None:
        m = spec.multiplexer
        lines += [f"    mux = (b >> {m.start}) & {m.mask}", f"    out[{m.name!r}] = mux"]
    for s in plain:
        lines += _decode_lines(s, index[s.name], "    ")
    if spec.multiplexer is not None:
        first = True
        for mux, signals in sorted(by_mux.items()):
            lines.append(f"    {'if' if first else 'elif'} mux == {mux}:")
            first = False
            for s in signals:
                lines += _decode_lines(s, index[s.name], "        ")
        lines += ["    else:", "        _mux_range(mux)"]
    if cb is not None:
        lines.append(f"    out['Checksum'] = data[{cb}]")
    lines.append("    return out")
    env = {"_range": _range, "_mux_range": _mux_range, "_length": FrameLengthError, "_checksum": ChecksumError,
           "_funpack": _FLOAT.unpack, "_table": CRC8_TABLE}
    return _build(spec.name, lines, env)


def build_encoder(spec: MessageSpec) -> Callable[[dict[str, float]], bytes]:
    plain, by_mux = _groups(spec)
    index = {s.name: i for i, s in enumerate(spec.signals)}
    _range, _missing, _mux_range = _errors(spec)
    known = frozenset(spec.by_name)
    lines = ["def _fn(values):", "    if not values.keys() <= _known: _unknown(values)"]
    if spec.multiplexer is None:
        packed = [s for s in spec.signals if s.name != "Checksum" or spec.checksum_byte is None]
        lines.append(f"    b = {_fill(spec, packed)}")
        for s in plain:
            lines += _encode_lines(s, index[s.name], "    ")
    else:
        m = spec.multiplexer
        lines += [f"    mux = values.get({m.name!r})", "    if mux is None: _missing_mux()"]
        first = True
        for mux, signals in sorted(by_mux.items()):
            fill = _fill(spec, [m, *plain, *signals])
            lines += [f"    {'if' if first else 'elif'} mux == {mux}:", f"        b = {fill} | {mux} << {m.start}"]
            first = False
            for s in signals:
                lines += _encode_lines(s, index[s.name], "        ")
        lines += ["    else:", "        _mux_range(mux)"]
        for s in plain:
            lines += _encode_lines(s, index[s.name], "    ")
    cb = spec.checksum_byte
    lines.append(f"    data = b.to_bytes({spec.length}, 'little')")
    if cb is not None:
        lines += [f"    c = {_crc_prefix(spec.key)}"]
        lines += [f"    c = _table[c ^ data[{i}]]" for i in range(spec.length) if i != cb]
        lines.append(f"    data = data[:{cb}] + bytes((c ^ 255,)) + data[{cb + 1}:]")
    lines.append("    return data")

    def _unknown(values: dict) -> None:
        bad = sorted(set(values) - known)
        raise EncodeError(spec.name, f"no signal named {bad[0]!r}")

    def _missing_mux() -> None:
        raise EncodeError(spec.name, f"multiplexer {spec.multiplexer.name} missing")

    env = {"_range": _range, "_missing": _missing, "_mux_range": _mux_range, "_known": known,
           "_unknown": _unknown, "_missing_mux": _missing_mux, "_fpack": _FLOAT.pack, "_table": CRC8_TABLE}
    return _build(spec.name, lines, env)
