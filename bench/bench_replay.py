"""Replay timing error: `cranehil replay`'s absolute monotonic schedule against python-can's `MessageSync`
(what `can_player` uses, python-can #1372) on the same recorded frames.

The error of a frame is its arrival minus its recorded time, less the least
such difference of the run: how far it comes after the log's spacing,
whatever each player takes to open its file; both players run 8 s of the rectangle's machine-bus frames at
speed 1, each reading its file as it plays (cranehil the MCAP, `MessageSync`
a BLF export of the same frames, as `can_player` would). On python-can's
virtual bus the arrival is when a listener thread took the frame; where
vcan0 exists (the test VM) the players also send to it, and the arrival is
the kernel's receive time stamp (SO_TIMESTAMPNS), which the listener's own
delays do not move. Every frame must arrive, in order, or the benchmark
fails. The drift is the error of the last frames: it grows with the log's
length when each frame is slept for on its own.
"""

import statistics
import tempfile
import threading
import time
from pathlib import Path

import can

from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.tools.replay import replay

from .bench_recorder import recorded_rectangle

SECONDS = 8.0


def _measure(play, expected: list[can.Message], interface: str = "virtual") -> list[float]:
    """Each frame's arrival minus its due time; a frame lost, added or out of order fails the benchmark. On
    "socketcan" (vcan0) the arrival is the kernel's receive time stamp, elsewhere when the listener took it."""
    channel = "vcan0" if interface == "socketcan" else "bench-replay"
    rx = can.Bus(interface=interface, channel=channel)
    tx = can.Bus(interface=interface, channel=channel)
    arrivals = []
    done = threading.Event()

    def listen():
        while not done.is_set():
            msg = rx.recv(0.1)
            if msg is not None:
                arrived = msg.timestamp if interface == "socketcan" else time.monotonic()
                arrivals.append((arrived, msg.arbitration_id, bytes(msg.data)))

    t = threading.Thread(target=listen)
    t.start()
    play(tx)
    time.sleep(0.2)
    done.set()
    t.join()
    rx.shutdown()
    tx.shutdown()
    got = [(ident, data) for _, ident, data in arrivals]
    want = [(m.arbitration_id, bytes(m.data)) for m in expected]
    if got != want:
        lost = len(want) - len(got)
        raise RuntimeError(f"replay: {len(got)} frames arrived of {len(want)} sent ({lost:+d} lost), or not in "
                           f"their order: the timing below would compare the wrong frames")
    spacing = [a - m.timestamp for (a, _, _), m in zip(arrivals, expected, strict=True)]
    return [x - min(spacing) for x in spacing]


def _report(name: str, errors: list[float]) -> float:
    errors_ms = sorted(1e3 * e for e in errors)
    drift = statistics.mean(e * 1e3 for e in errors[-50:])
    print(f"{name:34s} mean {statistics.mean(errors_ms):6.2f} ms, p99 {errors_ms[int(0.99 * len(errors_ms))]:6.2f} ms,"
          f" max {errors_ms[-1]:6.2f} ms, last 50 frames {drift:6.2f} ms")
    return drift


def main() -> None:
    with recorded_rectangle() as path, tempfile.TemporaryDirectory() as tmp:
        selection = FrameFilter(buses={"machine"}, end_s=SECONDS)
        frames = list(LogFrames(path, selection))
        blf = Path(tmp) / "machine.blf"
        with can.BLFWriter(str(blf)) as writer:
            for msg in frames:
                writer.on_message_received(msg)
        print(f"{len(frames)} frames over {frames[-1].timestamp - frames[0].timestamp:.1f} s")
        interfaces = ["virtual", *(["socketcan"] if Path("/sys/class/net/vcan0").exists() else [])]
        for interface in interfaces:
            where = "vcan0, kernel time" if interface == "socketcan" else "virtual bus"
            mine = _report(f"cranehil replay ({where})", _measure(
                lambda bus: replay(lambda: iter(LogFrames(path, selection)), bus.send), frames, interface))
            base = _report(f"can.MessageSync ({where})", _measure(
                lambda bus: [bus.send(msg) for msg in can.MessageSync(can.BLFReader(str(blf)))], frames, interface))
            print(f"ratio of the end-of-log error ({where}), MessageSync / cranehil: {base / max(mine, 1e-3):.1f}")
