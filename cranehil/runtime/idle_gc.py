"""Garbage collection moved into the idle part of real-time cycles.

CPython collects whenever allocations pass a threshold, wherever the program
is: a generation-2 pass over what a run has built up takes tens of ms and makes
a 10 ms cycle miss its deadline. While a real-time run goes, automatic
collection is off (`collecting_when_idle`); once a cycle, when its wait has at
least `MIN_SLACK_S` left, the young generations are collected (one cycle's
garbage: well under a millisecond) and what survives is frozen (moved to the
permanent generation, as `runner.frozen_heap` does with the start-up's
objects), so no collection ever walks the old ones. Cyclic garbage among
frozen objects waits for the end of the run, when the outermost freeze thaws.
A run that never has the slack still collects once the young generation holds
`FORCED_COUNT` new objects, so its memory stays bounded.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

MIN_SLACK_S = 0.002   # the least wait left in a cycle to collect in it, s: a young collection takes ~0.1-0.5 ms
FORCED_COUNT = 50_000   # new container objects after which a collection runs whatever the slack


class IdleCollector:
    """Collects at most once per cycle, in the cycle's wait (`collect_if`); `new_cycle` marks a cycle's start."""

    def __init__(self) -> None:
        self.pending = False
        self.collections = 0

    def new_cycle(self) -> None:
        self.pending = True

    def collect_if(self, slack_s: float) -> bool:
        """Collect the young generations and freeze the survivors if this cycle has not yet and `slack_s`
        (seconds left of its wait) is enough, or if garbage piled up regardless; True when it did (the
        caller's wait is then shorter than it was told)."""
        if not self.pending or (slack_s < MIN_SLACK_S and gc.get_count()[0] < FORCED_COUNT):
            return False
        self.pending = False
        gc.collect(1)
        gc.freeze()
        self.collections += 1
        return True


@contextlib.contextmanager
def collecting_when_idle() -> Iterator[IdleCollector]:
    """Automatic collection off for the block, an `IdleCollector` to collect with; the previous state after."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield IdleCollector()
    finally:
        if was_enabled:
            gc.enable()
