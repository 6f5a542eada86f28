"""Signals from frame columns, one numpy pass per message: what the codec does per frame, for whole chunks.

The frames of a chunk are grouped by identifier (the PGN for J1939 frames,
the source address kept as a column); for each DBC message the same checks as
`Codec.decode` reject a frame: the wrong length, a bad checksum (CRC-8 over
the PGN and the data, the table run over all frames at once), a raw value
outside the signal's range, an unknown multiplexer value. The rest become
float columns: shift and mask of the little-endian 64-bit payload, sign
extension, IEEE floats, scale and offset; a multiplexed signal is NaN in the
frames that do not carry it. `SignalColumns.rejected` counts per message.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from cranehil.dbc.checksum import message_checksums
from cranehil.dbc.codec import Codec, MessageSpec, SignalSpec
from cranehil.dbc.compiled import raw_bounds
from cranehil.dbc.j1939 import pgns_of, source_of

from .frame_columns import FrameColumns


@dataclass
class Decoded:
    """One message's frames in a batch: log time (s), sender, and a column per signal."""

    name: str
    t: np.ndarray
    source: np.ndarray   # int16, -1 for standard frames
    signals: dict[str, np.ndarray]


@dataclass
class SignalColumns:
    codec: Codec
    rejected: Counter[str] = field(default_factory=Counter)
    unknown: int = 0
    _by_key: dict[tuple[bool, int], MessageSpec] = field(default_factory=dict, init=False)

    def __post_init__(self) -> None:
        self._by_key = {(s.is_extended, s.key): s for s in self.codec.messages.values()}

    def decode(self, cols: FrameColumns, bus: int | None = None) -> list[Decoded]:
        """Every message of the codec's bus in `cols` (only the frames of bus index `bus` when given)."""
        keep = ~(cols.error | cols.remote)
        if bus is not None:
            keep &= cols.bus == bus
        idx = np.flatnonzero(keep)
        arb, ext = cols.arbitration_id[idx], cols.extended[idx]
        key = np.where(ext, pgns_of(arb), arb) * 2 + ext   # one integer per (extended, key)
        uniq, inverse = np.unique(key, return_inverse=True)
        out = []
        order = np.argsort(inverse, kind="stable")
        bounds = np.searchsorted(inverse[order], np.arange(len(uniq) + 1))
        for g, k in enumerate(uniq):
            spec = self._by_key.get((bool(k & 1), int(k >> 1)))
            rows = idx[order[bounds[g]:bounds[g + 1]]]
            if spec is None:
                self.unknown += len(rows)
                continue
            decoded = self._message(spec, cols, rows)
            if decoded is not None:
                out.append(decoded)
        return out

    def _message(self, spec: MessageSpec, cols: FrameColumns, rows: np.ndarray) -> Decoded | None:
        ok = cols.dlc[rows] == spec.length
        data = cols.data[rows, :8]
        if spec.checksum_byte is not None:
            ok &= message_checksums(spec.key, data, spec.length, spec.checksum_byte) == data[:, spec.checksum_byte]
        payload = np.ascontiguousarray(data).view("<u8")[:, 0]
        signals: dict[str, np.ndarray] = {}
        mux = None
        if spec.multiplexer is not None:
            m = spec.multiplexer
            mux = (payload >> np.uint64(m.start)) & np.uint64(m.mask)
            ok &= np.isin(mux, np.array(sorted(spec.mux_values), np.uint64))
            signals[m.name] = mux.astype(float)
        for s in spec.signals:
            if s.is_multiplexer or (s.name == "Checksum" and spec.checksum_byte is not None):
                continue
            present = np.ones(len(rows), bool) if s.mux_ids is None else np.isin(
                mux, np.array(sorted(s.mux_ids), np.uint64))
            value, in_range = _signal(s, payload)
            ok &= in_range | ~present
            signals[s.name] = np.where(present, value, np.nan)
        if spec.checksum_byte is not None:
            signals["Checksum"] = data[:, spec.checksum_byte].astype(float)
        bad = int(len(rows) - ok.sum())
        if bad:
            self.rejected[spec.name] += bad
        if not ok.any():
            return None
        arb = cols.arbitration_id[rows[ok]]
        source = np.where(cols.extended[rows[ok]], source_of(arb), -1).astype(np.int16)
        return Decoded(spec.name, cols.log_time_ns[rows[ok]] * 1e-9, source, {k: v[ok] for k, v in signals.items()})


def _signal(s: SignalSpec, payload: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Physical values and the in-range flag of one signal."""
    raw = (payload >> np.uint64(s.start)) & np.uint64(s.mask)
    if s.is_float:
        value = raw.astype(np.uint32).view(np.float32).astype(float)
        return value, (value >= s.minimum) & (value <= s.maximum)
    r = raw.astype(np.int64)
    if s.signed:
        r = np.where(r >= 1 << (s.length - 1), r - (1 << s.length), r)
    lo, hi = raw_bounds(s)
    value = r.astype(float) if s.scale == 1.0 and s.offset == 0.0 else r * s.scale + s.offset
    return value, (r >= lo) & (r <= hi)
