"""Reading a log back: 1 M raw frames as they are (against python-can's BLF reader, goal >= 3x faster), then
decoding them for analysis: to signals, streamed from MCAP in columns (`FrameReader` batches,
`SignalColumns`), against python-can's BLF reader plus cantools' `decode_message` on the same frames (goal >= 2x
faster, memory flat); the per-frame path (`LogFrames` and the codec) is shown too.

The frames are the rectangle run's, repeated with shifted timestamps to 1 M,
written once as MCAP (python-can's `.mcap` writer, raw frames) and once as BLF.
Each side counts the signal values it decoded. Memory is the resident set's
growth while decoding. The columnar scanner is compiled (or loaded from
numba's cache) on a warm-up read before the timed runs; that time is printed
apart.
"""

import contextlib
import os
import tempfile
import time
from pathlib import Path

import can
import cantools
import numpy as np

from cranehil.dbc import MACHINE_DBC, RIG_DBC
from cranehil.dbc.errors import ProtocolError
from cranehil.rig.recording.frame_columns import FrameReader
from cranehil.rig.recording.log_reader import LogFrames
from cranehil.rig.recording.signal_columns import SignalColumns

from .bench_recorder import recorded_rectangle

TARGET_FRAMES = 1_000_000


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def _write(frames: list[can.Message], tmp: Path) -> tuple[Path, Path]:
    mcap_path, blf_path = tmp / "big.mcap", tmp / "big.blf"
    span = frames[-1].timestamp - frames[0].timestamp + 0.01
    mcap_writer, blf_writer = can.Logger(str(mcap_path)), can.BLFWriter(str(blf_path))
    n = 0
    while n < TARGET_FRAMES:
        shift = span * (n // len(frames))
        for m in frames:
            msg = can.Message(timestamp=m.timestamp + shift, arbitration_id=m.arbitration_id, data=m.data,
                              is_extended_id=m.is_extended_id, channel=m.channel)
            mcap_writer.on_message_received(msg)
            blf_writer.on_message_received(can.Message(timestamp=msg.timestamp, arbitration_id=m.arbitration_id,
                                                       data=m.data, is_extended_id=m.is_extended_id,
                                                       channel=0 if m.channel == "machine" else 1))
            n += 1
            if n >= TARGET_FRAMES:
                break
    mcap_writer.stop()
    blf_writer.stop()
    return mcap_path, blf_path


def _columns(path: Path) -> tuple[float, int, float]:
    rss0, peak = _rss_mb(), 0.0
    t0 = time.perf_counter()
    reader = FrameReader(path)
    decoders = [SignalColumns(reader.log.codecs[bus]) for bus in reader.buses]
    signals = 0
    for batch in reader.batches():
        for i, decoder in enumerate(decoders):
            for message in decoder.decode(batch, i):
                signals += sum(len(v) - int(np.isnan(v).sum()) for v in message.signals.values())
        peak = max(peak, _rss_mb() - rss0)
    return time.perf_counter() - t0, signals, peak


def _per_frame(path: Path) -> tuple[float, int, float]:
    rss0, peak = _rss_mb(), 0.0
    t0 = time.perf_counter()
    frames = LogFrames(path)
    signals = 0
    for k, msg in enumerate(frames):
        with contextlib.suppress(ProtocolError):  # an undecodable frame counts as no signals, as in the baseline
            signals += len(frames.codecs[msg.channel].decode(msg.arbitration_id, bytes(msg.data),
                                                             msg.is_extended_id).values)
        if k % 100_000 == 0:
            peak = max(peak, _rss_mb() - rss0)
    return time.perf_counter() - t0, signals, peak


def _baseline(path: Path) -> tuple[float, int, float]:
    dbs = {0: cantools.database.load_file(str(MACHINE_DBC)), 1: cantools.database.load_file(str(RIG_DBC))}
    rss0, peak = _rss_mb(), 0.0
    t0 = time.perf_counter()
    signals = 0
    for k, msg in enumerate(can.BLFReader(str(path))):
        with contextlib.suppress(KeyError, cantools.database.DecodeError):  # frames cantools cannot match
            signals += len(dbs[msg.channel].decode_message(msg.arbitration_id, msg.data))
        if k % 100_000 == 0:
            peak = max(peak, _rss_mb() - rss0)
    return time.perf_counter() - t0, signals, peak


def _raw_reads(mcap_path: Path, blf_path: Path) -> None:
    """The raw frames alone read back: in columns, as `can.Message`s, and python-can's BLF reader (goal: >= 3x
    faster than it); each must give every frame."""
    reads = [("cranehil: raw frames in columns", lambda: sum(len(c) for c in FrameReader(mcap_path).batches())),
             ("cranehil: raw frames as can.Message", lambda: sum(1 for _ in LogFrames(mcap_path))),
             ("baseline: can.BLFReader", lambda: sum(1 for _ in can.BLFReader(str(blf_path))))]
    seconds = []
    for label, read in reads:
        t0 = time.perf_counter()
        n = read()
        seconds.append(time.perf_counter() - t0)
        if n != TARGET_FRAMES:
            raise RuntimeError(f"{label}: {n} frames read of {TARGET_FRAMES} written")
        print(f"{label:36s} {n / seconds[-1]:12,.0f} frames/s ({seconds[-1]:.2f} s)")
    print(f"raw read ratio to the BLF reader: columns {seconds[2] / seconds[0]:.1f}x, messages "
          f"{seconds[2] / seconds[1]:.1f}x; file sizes MCAP {mcap_path.stat().st_size / 1e6:.1f} MB (raw only, the "
          f"python-can plugin's), BLF {blf_path.stat().st_size / 1e6:.1f} MB")


def main() -> None:
    with recorded_rectangle() as source:
        frames = list(can.LogReader(str(source)))
    warm = time.perf_counter()
    with recorded_rectangle() as source:
        _columns(source)   # numba compiles the scanner on a fresh install, or loads it from its cache
    print(f"column scanner ready in {time.perf_counter() - warm:.2f} s (compile or cache load, not timed below)")
    with tempfile.TemporaryDirectory() as tmp:
        mcap_path, blf_path = _write(frames, Path(tmp))
        _raw_reads(mcap_path, blf_path)
        rows = [("cranehil: MCAP in columns", _columns(mcap_path)),
                ("cranehil: MCAP per frame", _per_frame(mcap_path)),
                ("baseline: BLF + cantools", _baseline(blf_path))]
    for label, (seconds, signals, mb) in rows:
        print(f"{label:28s} {TARGET_FRAMES / seconds:10,.0f} frames/s ({seconds:.2f} s, {signals:,} signal values, "
              f"memory +{mb:.0f} MB)")
    base = rows[-1][1][0]
    print(f"ratio columns / baseline speed: {base / rows[0][1][0]:.2f}; "
          f"per frame / baseline: {base / rows[1][1][0]:.2f}")
