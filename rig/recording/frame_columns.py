"""The raw frames of a recording as columns: chunk by chunk into numpy arrays, without a Python object per frame.

Reading 1 M frames through `mcap.reader` and `json.loads` costs several µs a
frame; analysis needs them far faster. This reader takes the summary's chunk
index, reads and decompresses one chunk at a time (zstd or lz4, as the MCAP
specification allows), and a compiled scan walks the chunk's records: each
Message record on a raw-frame channel is a batch of binary columns (format
2, `frame_batch`), copied into the columns.
Memory is one chunk plus its columns. Frames come in file order, which for
the recorder and the `.mcap` plugin is time order; a batch whose records do not fit
its header is counted in `bad`, not yielded. A file without a summary (cut
short) is refused with the file named, as `LogFrames` does.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cranehil.runtime.jit import njit

from .frame_batch import MAX_DATA
from .log_reader import FrameFilter, LogFrames

OP_MESSAGE = 0x05
_CHUNK_HEAD = struct.Struct("<BQQQQI")   # opcode, record length, start, end, uncompressed size, crc


@dataclass
class FrameColumns:
    """One chunk's frames; `bus` indexes `FrameReader.buses`."""

    bus: np.ndarray          # int8
    log_time_ns: np.ndarray  # int64
    timestamp_s: np.ndarray  # float64, the bus time stamp
    arbitration_id: np.ndarray  # int64
    extended: np.ndarray     # bool
    error: np.ndarray        # bool
    remote: np.ndarray       # bool
    dlc: np.ndarray          # int16: the data length in bytes
    fd_flags: np.ndarray     # uint8: `frame_batch.FD`, `BRS`, `ESI`
    data: np.ndarray         # uint8, (n, 64), zero past the data

    def __len__(self) -> int:
        return len(self.bus)


@njit(cache=True, nogil=True)
def _le(buf, p, size):
    """The little-endian unsigned integer of `size` bytes at p."""
    value = np.int64(0)
    for i in range(size):
        value |= np.int64(buf[p + i]) << (8 * i)
    return value


@njit(cache=True, nogil=True)
def _batch(buf, p, end, n, cols, bus_id, t):
    """Unpack a format-2 batch (`frame_batch`) in buf[p:end] from row n; the next row, or -1 when malformed."""
    ts, arb, ext, err, rem, dlc, fd, data, bus, log_time = cols
    if end - p < 8 or buf[p] != 2 or (buf[p + 1] != 8 and buf[p + 1] != 64):
        return -1
    width = np.int64(buf[p + 1])
    count = _le(buf, p + 4, 4)
    logged, stamps = p + 8, p + 8 + 8 * count
    idents = stamps + 8 * count
    lengths = idents + 4 * count
    flags = lengths + count
    payload = flags + count
    if payload + width * count != end:
        return -1
    for k in range(count):   # every length fits the width (a remote frame's is its DLC)
        if buf[lengths + k] > width and not buf[idents + 4 * k + 3] & 0x40:
            return -1
    for k in range(count):
        ident = _le(buf, idents + 4 * k, 4)
        log_time[n] = t + buf[logged + 8 * k:logged + 8 * k + 8].view(np.int64)[0]
        ts[n] = (log_time[n] + buf[stamps + 8 * k:stamps + 8 * k + 8].view(np.int64)[0]) / 1e9
        arb[n] = ident & 0x1FFFFFFF
        ext[n] = (ident & 0x80000000) != 0
        rem[n] = (ident & 0x40000000) != 0
        err[n] = (ident & 0x20000000) != 0
        dlc[n] = buf[lengths + k]
        fd[n] = buf[flags + k]
        data[n, :width] = buf[payload + width * k:payload + width * (k + 1)]
        bus[n] = bus_id
        n += 1
    return n


@njit(cache=True, nogil=True)
def _scan(buf, bus_of_channel, cols):
    """Walk a chunk's records into the columns (`_COLUMNS`' order); returns (frames, bad batches)."""
    n, bad, p, size = 0, 0, 0, len(buf)
    while p + 9 <= size:
        op = buf[p]
        length = _le(buf, p + 1, 8)
        body = p + 9
        p = body + length
        if op != OP_MESSAGE or length < 22 or p > size:
            continue
        channel = np.int64(buf[body]) | (np.int64(buf[body + 1]) << 8)
        if channel >= len(bus_of_channel) or bus_of_channel[channel] < 0:
            continue
        t = _le(buf, body + 6, 8)
        after = _batch(buf, body + 22, p, n, cols, bus_of_channel[channel], t)
        if after < 0:
            bad += 1
        else:
            n = after
    return n, bad


class FrameReader:
    """Iterate a recording's raw frames as `FrameColumns`, one chunk at a time."""

    def __init__(self, path: str | Path, buses: set[str] | None = None, *, log: LogFrames | None = None,
                 window_ns: tuple[int | None, int | None] = (None, None)):
        """The raw frames of `buses` (default all) of the file, or of the already opened `log`; chunks wholly
        outside `window_ns` (log times, inclusive) are skipped."""
        self.log = log or LogFrames(path, FrameFilter(buses=buses))   # checks the file, finds the frame channels
        self.path = self.log.path
        summary = self.log.summary
        wanted = {t for t, b in self.log.topics.items() if buses is None or b in buses}
        self.buses = sorted({self.log.topics[t] for t in wanted})
        channels = {cid: self.buses.index(self.log.topics[ch.topic]) for cid, ch in summary.channels.items()
                    if ch.topic in wanted}
        self._bus_of_channel = np.full(max(summary.channels) + 1, -1, np.int8)
        for cid, b in channels.items():
            self._bus_of_channel[cid] = b
        start, end = window_ns
        self._chunks = sorted((c for c in summary.chunk_indexes
                               if (start is None or c.message_end_time >= start)
                               and (end is None or c.message_start_time <= end)),
                              key=lambda c: c.chunk_start_offset)
        self._wanted = set(channels)
        self.frame_count = self.log.frame_count
        self.bad = 0

    def __iter__(self) -> Iterator[FrameColumns]:
        with open(self.path, "rb") as f:
            for index in self._chunks:
                if index.message_index_offsets and not self._wanted & index.message_index_offsets.keys():
                    continue
                f.seek(index.chunk_start_offset)
                records = _records(f.read(index.chunk_length), index.compression, self.path)
                yield self._columns(np.frombuffer(records, np.uint8))

    def batches(self, min_frames: int = 1 << 16) -> Iterator[FrameColumns]:
        """Chunks joined into batches of at least `min_frames` (the last may be smaller): numpy's per-call cost
        is paid per batch, memory stays at one batch."""
        pending: list[FrameColumns] = []
        count = 0
        for cols in self:
            pending.append(cols)
            count += len(cols)
            if count >= min_frames:
                yield _join(pending)
                pending, count = [], 0
        if pending:
            yield _join(pending)

    def _columns(self, buf: np.ndarray) -> FrameColumns:
        cap = max(len(buf) // 30, 1)   # a frame takes at least 30 B (format 2: 22 B and 8 of data)
        cols = FrameColumns(np.zeros(cap, np.int8), np.zeros(cap, np.int64), np.zeros(cap), np.zeros(cap, np.int64),
                            np.zeros(cap, bool), np.zeros(cap, bool), np.zeros(cap, bool), np.zeros(cap, np.int16),
                            np.zeros(cap, np.uint8), np.zeros((cap, MAX_DATA), np.uint8))
        n, bad = _scan(buf, self._bus_of_channel, tuple(getattr(cols, k) for k in _COLUMNS))
        self.bad += bad
        return FrameColumns(*(getattr(cols, k)[:n] for k in FrameColumns.__dataclass_fields__))


_COLUMNS = ("timestamp_s", "arbitration_id", "extended", "error", "remote", "dlc", "fd_flags", "data", "bus",
            "log_time_ns")   # the order the scan takes them in


def _join(parts: list[FrameColumns]) -> FrameColumns:
    if len(parts) == 1:
        return parts[0]
    return FrameColumns(*(np.concatenate([getattr(p, k) for p in parts]) for k in FrameColumns.__dataclass_fields__))


def _records(chunk: bytes, compression: str, path: Path) -> bytes:
    """The records inside a chunk record (opcode, length, chunk fields), decompressed."""
    _, _, _, _, size, _ = _CHUNK_HEAD.unpack_from(chunk, 0)
    p = _CHUNK_HEAD.size
    (clen,) = struct.unpack_from("<I", chunk, p)
    p += 4 + clen
    (rlen,) = struct.unpack_from("<Q", chunk, p)
    data = chunk[p + 8:p + 8 + rlen]
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    if compression == "":
        return data
    raise ValueError(f"{path}: chunk compression {compression!r} is not one MCAP defines")
