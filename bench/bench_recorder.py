"""Recorder throughput and file size against python-can's BLF writer on the same frames (goal >= 100 k frames/s).

The frames are those of a recorded rectangle run (both buses). The recorder
writes each one twice, raw and decoded through the DBC (JSON, chunked, zstd);
the baseline in the same run is `can.BLFWriter` writing the raw frames only,
which is what a plain bus logger does.
"""

import contextlib
import tempfile
import time
from pathlib import Path

import can

from cranehil.dbc.codec import bus_codecs
from cranehil.rig.recording.recorder import RecorderNode
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario


@contextlib.contextmanager
def recorded_rectangle():
    """The path of a freshly recorded rectangle run, removed afterwards."""
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / "source.mcap"
        run_scenario(load_scenario("rectangle"), RunOptions(out=source))
        yield source


def _frames() -> list[can.Message]:
    with recorded_rectangle() as source:
        return list(can.LogReader(str(source)))


def _recorder(frames: list[can.Message], out: Path) -> float:
    rec = RecorderNode(bus_codecs(), out, attachments=[], metadata={},
                       background=False)  # on one core: the node and its writing in this process
    t0 = time.perf_counter()
    tick = frames[0].timestamp
    for msg in frames:
        if msg.timestamp >= tick + 0.01:
            rec.step(tick)
            tick = msg.timestamp
        rec.now = msg.timestamp
        rec.handle_frame(msg.channel, msg)
    rec.step(tick)
    rec.close()
    return time.perf_counter() - t0


def _blf(frames: list[can.Message], out: Path) -> float:
    t0 = time.perf_counter()
    writer = can.BLFWriter(str(out))
    for msg in frames:
        writer.on_message_received(msg)
    writer.stop()
    return time.perf_counter() - t0


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        frames = _frames()
        rec_s = _recorder(frames, tmp / "rec.mcap")
        blf_s = _blf(frames, tmp / "base.blf")
        rec_mb, blf_mb = (tmp / "rec.mcap").stat().st_size / 1e6, (tmp / "base.blf").stat().st_size / 1e6
    n = len(frames)
    print(f"recorder, raw + decoded to MCAP: {n / rec_s:10,.0f} frames/s  ({n} frames in {rec_s:.2f} s, "
          f"{rec_mb:.2f} MB, {rec_mb * 1e6 / n:.1f} B/frame)")
    print(f"baseline can.BLFWriter, raw:     {n / blf_s:10,.0f} frames/s  ({blf_s:.2f} s, {blf_mb:.2f} MB, "
          f"{blf_mb * 1e6 / n:.1f} B/frame)")
    print(f"ratio recorder / BLF: speed {blf_s / rec_s:.2f}, size {rec_mb / blf_mb:.2f}")
