"""The real-time clock: a drift-free periodic schedule on the monotonic clock.

Deadlines are `start + k * period`, never `last wake-up + period`, so sleeping
late never accumulates error. While it waits the clock hands the time to an
`idle(timeout)` callback (the runner pumps the bus ports there) until `SPIN_S`
before the deadline, and spins on the clock for the rest: an OS wakes a
sleeper up to a millisecond late, the spin costs 5 % of a core.

A wake-up's lateness is measured against the deadline it waited for. One more
than a period late (the process stalled, or the idle work overran) has let
the next deadlines pass too: each of those cycles is counted as missed and
skipped, and the schedule resumes on its grid.
"""

from __future__ import annotations

import time
from collections.abc import Callable

TICK_S = 0.01   # the rig's cycle and lockstep tick, s: every node's period
SPIN_S = 0.0005  # the last part of a wait spent spinning on the clock, s
LATE_THRESHOLDS_S = (0.001, 0.005, 0.010)   # wake-ups later than these are counted (RealTimeClock.late_counts)


class RealTimeClock:
    def __init__(self, period_s: float, monotonic: Callable[[], float] = time.monotonic):
        if period_s <= 0:
            raise ValueError(f"clock period must be positive, got {period_s}")
        self.period_s = period_s
        self._monotonic = monotonic
        self._start = monotonic()
        self.cycle = 0
        self.missed = 0
        self.lateness: list[float] = []

    def now(self) -> float:
        """Seconds since the clock started."""
        return self._monotonic() - self._start

    def deadline(self, cycle: int) -> float:
        return cycle * self.period_s

    def wait_next(self, idle: Callable[[float], object] = time.sleep) -> float:
        """Wait for the next deadline; return its scheduled time (seconds since start)."""
        self.cycle += 1
        target = self.deadline(self.cycle)
        while (remaining := target - self.now()) > SPIN_S:
            idle(remaining - SPIN_S)
        while self.now() < target:
            pass
        late = self.now() - target
        self.lateness.append(late)
        if late > self.period_s:   # the next deadlines have passed as well: those cycles are missed
            skipped = int(late / self.period_s)
            self.missed += skipped
            self.cycle += skipped
            target = self.deadline(self.cycle)
        return target

    def late_counts(self) -> dict[str, int]:
        """How many wake-ups were later than each of LATE_THRESHOLDS_S, keyed `late_over_1ms` and so on."""
        return {f"late_over_{threshold * 1e3:.0f}ms": sum(late > threshold for late in self.lateness)
                for threshold in LATE_THRESHOLDS_S}
