"""Replay timing error: `cranehil replay`'s absolute monotonic schedule against python-can's `MessageSync`
(what `can_player` uses, python-can #1372) on the same recorded frames, sent to a virtual bus.

The error of a frame is its arrival (monotonic) minus its due time, start +
(t − t_first); both players run 8 s of the rectangle's machine-bus frames at
speed 1. The drift is the error of the last frames: it grows with the log's
length when each frame is slept for on its own.
"""

import statistics
import threading
import time

import can

from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.tools.replay import replay

from .bench_recorder import recorded_rectangle

SECONDS = 8.0


def _measure(play) -> list[float]:
    rx = can.Bus(interface="virtual", channel="bench-replay")
    tx = can.Bus(interface="virtual", channel="bench-replay")
    arrivals = []
    done = threading.Event()

    def listen():
        while not done.is_set():
            msg = rx.recv(0.1)
            if msg is not None:
                arrivals.append(time.monotonic())

    t = threading.Thread(target=listen)
    t.start()
    start = time.monotonic()
    offsets = play(tx)
    time.sleep(0.2)
    done.set()
    t.join()
    rx.shutdown()
    tx.shutdown()
    return [a - (start + o) for a, o in zip(arrivals, offsets, strict=False)]


def _report(name: str, errors: list[float]) -> float:
    errors_ms = sorted(1e3 * e for e in errors)
    drift = statistics.mean(e * 1e3 for e in errors[-50:])
    print(f"{name:34s} mean {statistics.mean(errors_ms):6.2f} ms, p99 {errors_ms[int(0.99 * len(errors_ms))]:6.2f} ms,"
          f" max {errors_ms[-1]:6.2f} ms, last 50 frames {drift:6.2f} ms")
    return drift


def main() -> None:
    with recorded_rectangle() as path:
        frames = [m for m in LogFrames(path, FrameFilter(buses={"machine"})) if m.timestamp < SECONDS]
    t0 = frames[0].timestamp
    offsets = [m.timestamp - t0 for m in frames]

    def ours(bus):
        replay(lambda: [can.Message(timestamp=m.timestamp, arbitration_id=m.arbitration_id, data=m.data,
                                    is_extended_id=m.is_extended_id) for m in frames], bus.send)
        return offsets

    def message_sync(bus):
        for msg in can.MessageSync([can.Message(timestamp=m.timestamp, arbitration_id=m.arbitration_id,
                                                data=m.data, is_extended_id=m.is_extended_id) for m in frames]):
            bus.send(msg)
        return offsets

    print(f"{len(frames)} frames over {offsets[-1]:.1f} s")
    mine = _report("cranehil replay (absolute schedule)", _measure(ours))
    base = _report("can.MessageSync (can_player)", _measure(message_sync))
    print(f"ratio of the end-of-log error, MessageSync / cranehil: {base / max(mine, 1e-3):.1f}")
