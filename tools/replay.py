"""Putting recorded frames back on a bus with their original timing.

Every frame is scheduled against the monotonic clock at an absolute time,
start + (t_frame − t_first) / speed, sleeping until just before it and then
spinning the last `SPIN_S`; so a late frame does not delay the ones after it and
the error does not accumulate (python-can's `MessageSync`, behind `can_player`,
sleeps frame by frame and drifts: python-can #1372). Looping replays the log
again from its start, each pass scheduled after the previous one.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import can

from cranehil.runtime.clock import SPIN_S
from cranehil.runtime.runner import frozen_heap

SWITCH_S = 2e-4   # the GIL's switch interval while playing (Python's 5 ms): the log's read-ahead waits, not a frame
BIN_S = 1e-5   # lateness is counted in 10 µs bins: quantiles of a replay that loops for hours in bounded memory


@dataclass
class ReplayStats:
    frames: int = 0
    passes: int = 0
    max_lateness_s: float = 0.0
    bins: Counter[int] = field(default_factory=Counter)   # frames per lateness bin (BIN_S)

    def add_lateness(self, late_s: float) -> None:
        self.max_lateness_s = max(self.max_lateness_s, late_s)
        self.bins[max(0, int(late_s / BIN_S))] += 1

    def lateness_quantile_s(self, q: float) -> float:
        """The lateness that a fraction `q` of the frames kept to (the upper edge of its bin)."""
        seen, want = 0, q * sum(self.bins.values())
        for b in sorted(self.bins):
            seen += self.bins[b]
            if seen >= want:
                return (b + 1) * BIN_S
        return 0.0


def replay(frames: Callable[[], Iterable[can.Message]], send: Callable[[can.Message], None], *, speed: float = 1.0,
           loops: int = 1, clock: Callable[[], float] = time.monotonic,
           sleep: Callable[[float], None] = time.sleep) -> ReplayStats:
    """Send the frames `frames()` yields at their recorded spacing divided by `speed`; `loops` passes
    (0: until interrupted). `send` gets each frame with its timestamp set to the replay time."""
    if speed <= 0:
        raise ValueError(f"replay speed {speed} must be positive")
    stats = ReplayStats()
    switch = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_S)
    try:
        with frozen_heap():   # the log's and the interpreter's objects out of the collector's way while it plays
            return _play(frames, send, speed, loops, clock, sleep, stats)
    finally:
        sys.setswitchinterval(switch)


def _play(frames: Callable[[], Iterable[can.Message]], send: Callable[[can.Message], None], speed: float, loops: int,
          clock: Callable[[], float], sleep: Callable[[float], None], stats: ReplayStats) -> ReplayStats:
    start = None   # the schedule starts with the first frame in hand: opening the log takes its time
    offset = 0.0   # replay seconds taken by the passes before this one
    while loops == 0 or stats.passes < loops:
        first = last = None
        for msg in frames():
            if first is None:
                first = msg.timestamp
                start = clock() if start is None else start
            last = msg.timestamp
            due = start + offset + (msg.timestamp - first) / speed
            now = clock()
            if now < due:   # (a frame of a burst already due goes at once)
                if due - now > SPIN_S:
                    sleep(due - now - SPIN_S)
                while (now := clock()) < due:
                    pass
            stats.add_lateness(now - due)
            msg.timestamp = due - start
            send(msg)
            stats.frames += 1
        stats.passes += 1
        if first is None:
            break
        offset += (last - first) / speed + 0.01
    return stats
