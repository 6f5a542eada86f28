"""Putting recorded frames back on a bus with their original timing.

Every frame is scheduled against the monotonic clock at an absolute time,
start + (t_frame − t_first) / speed, sleeping until just before it and then
spinning the last `SPIN_S`; so a late frame does not delay the ones after it and
the error does not accumulate (python-can's `MessageSync`, behind `can_player`,
sleeps frame by frame and drifts: python-can #1372). Looping replays the log
again from its start, each pass scheduled after the previous one.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import can

SPIN_S = 0.0005


@dataclass
class ReplayStats:
    frames: int = 0
    passes: int = 0
    max_lateness_s: float = 0.0
    lateness_s: list[float] = field(default_factory=list)   # per frame, when asked to keep them


def replay(frames: Callable[[], Iterable[can.Message]], send: Callable[[can.Message], None], *, speed: float = 1.0,
           loops: int = 1, clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep,
           keep_lateness: bool = False) -> ReplayStats:
    """Send the frames `frames()` yields at their recorded spacing divided by `speed`; `loops` passes
    (0: until interrupted). `send` gets each frame with its timestamp set to the replay time."""
    if speed <= 0:
        raise ValueError(f"replay speed {speed} must be positive")
    stats = ReplayStats()
    start = clock()
    offset = 0.0   # replay seconds taken by the passes before this one
    while loops == 0 or stats.passes < loops:
        first = last = None
        for msg in frames():
            if first is None:
                first = msg.timestamp
            last = msg.timestamp
            due = start + offset + (msg.timestamp - first) / speed
            ahead = due - clock()
            if ahead > SPIN_S:
                sleep(ahead - SPIN_S)
            while clock() < due:
                pass
            late = clock() - due
            stats.max_lateness_s = max(stats.max_lateness_s, late)
            if keep_lateness:
                stats.lateness_s.append(late)
            msg.timestamp = due - start
            send(msg)
            stats.frames += 1
        stats.passes += 1
        if first is None:
            break
        offset += (last - first) / speed + 0.01
    return stats
