"""Decoding a log for analysis: 1 M frames to signals, streamed from MCAP through the project's codec, against
python-can's BLF reader plus cantools' `decode_message` on the same frames (goal >= 2x faster, memory flat).

The frames are the rectangle run's, repeated with shifted timestamps to 1 M,
written once as MCAP (python-can's `.mcap` writer, raw frames) and once as BLF.
Memory is the resident set's growth while decoding.
"""

import contextlib
import os
import tempfile
import time
from pathlib import Path

import can
import cantools

from cranehil.dbc import MACHINE_DBC, RIG_DBC
from cranehil.dbc.errors import ProtocolError
from cranehil.tools.log_frames import LogFrames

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


def _ours(path: Path) -> tuple[float, int, float]:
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


def main() -> None:
    with recorded_rectangle() as source:
        frames = list(can.LogReader(str(source)))
    with tempfile.TemporaryDirectory() as tmp:
        mcap_path, blf_path = _write(frames, Path(tmp))
        ours_s, ours_signals, ours_mb = _ours(mcap_path)
        base_s, base_signals, base_mb = _baseline(blf_path)
    print(f"cranehil: MCAP + codec     {TARGET_FRAMES / ours_s:9,.0f} frames/s ({ours_s:.1f} s, {ours_signals:,} "
          f"signals, memory +{ours_mb:.0f} MB)")
    print(f"baseline: BLF + cantools   {TARGET_FRAMES / base_s:9,.0f} frames/s ({base_s:.1f} s, {base_signals:,} "
          f"signals, memory +{base_mb:.0f} MB)")
    print(f"ratio cranehil / baseline speed: {base_s / ours_s:.2f}")
