"""Garbage collection moved into the idle part of real-time cycles.

CPython collects whenever allocations pass a threshold, wherever the program
is, so a collection can land in the middle of a 10 ms cycle. While a real-time
run goes, automatic collection is off (`collecting_when_idle`). Once a cycle,
when its wait has at least `MIN_SLACK_S` left, the young generations are
collected, and every `FULL_EVERY_CYCLES` the old one too: the start-up's heap
is frozen (`runner.frozen_heap`), so even that pass walks only what the run
keeps. A cycle that never has the slack still collects, wherever it is, once
`FORCED_COUNT` new objects are waiting, so memory stays bounded.
"""

from __future__ import annotations

import contextlib
import gc
import threading
from collections.abc import Iterator

MIN_SLACK_S = 0.002   # the least wait left in a cycle to collect in it, s: a young collection takes ~0.1-0.5 ms
FULL_EVERY_CYCLES = 1000   # a collection of every generation every 10 s of 10 ms cycles
FORCED_COUNT = 50_000   # new container objects after which a collection runs whatever the slack


class IdleCollector:
    """Collects at most once per cycle (`collect_if`, in the cycle's wait; `forced`, in an overloaded one);
    `new_cycle` marks a cycle's start."""

    def __init__(self) -> None:
        self.pending = False
        self.collections = 0

    def new_cycle(self) -> None:
        self.pending = True

    def collect_if(self, slack_s: float) -> bool:
        """Collect if this cycle has not yet and `slack_s` (seconds left of its wait) is enough; True when it
        did (the caller's wait is then shorter than it was told)."""
        if not self.pending or slack_s < MIN_SLACK_S:
            return False
        self._collect()
        return True

    def forced(self) -> None:
        """Collect now if garbage piled up: for cycles that are always late, whose waits never come."""
        if gc.get_count()[0] >= FORCED_COUNT:
            self._collect()

    def _collect(self) -> None:
        self.pending = False
        self.collections += 1
        gc.collect(2 if self.collections % FULL_EVERY_CYCLES == 0 else 1)


_lock = threading.Lock()
_runs = 0   # real-time runs now going (in threads of this process): the last to end restores the state
_was_enabled = True


@contextlib.contextmanager
def collecting_when_idle() -> Iterator[IdleCollector]:
    """Automatic collection off for the block, an `IdleCollector` to collect with; the state before it back
    when the last such block of the process ends."""
    global _runs, _was_enabled
    with _lock:
        if _runs == 0:
            _was_enabled = gc.isenabled()
            gc.disable()
        _runs += 1
    try:
        yield IdleCollector()
    finally:
        with _lock:
            _runs -= 1
            if _runs == 0 and _was_enabled:
                gc.enable()
