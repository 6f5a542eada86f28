"""The real-time clock keeps its schedule: late wake-ups do not accumulate, missed cycles are counted."""

import time

import numpy as np
import pytest

from cranehil.runtime.clock import SPIN_S, RealTimeClock


class FakeTime:
    """A monotonic clock whose sleeps overshoot by a seeded random amount, like a loaded OS; reading it takes
    a microsecond."""

    def __init__(self, seed: int, max_overshoot_s: float):
        self.t = 100.0
        self.rng = np.random.default_rng(seed)
        self.max_overshoot_s = max_overshoot_s
        self.sleeps = 0

    def monotonic(self) -> float:
        self.t += 1e-6
        return self.t

    def sleep(self, dt: float) -> None:
        self.sleeps += 1
        self.t += dt + self.rng.uniform(0.0, self.max_overshoot_s)


def test_no_drift_over_many_cycles_despite_late_wakeups():
    fake = FakeTime(seed=3, max_overshoot_s=0.004)
    clock = RealTimeClock(0.01, monotonic=fake.monotonic)
    deadlines = [clock.wait_next(fake.sleep) for _ in range(100_000)]
    assert deadlines[-1] == clock.deadline(100_000)
    # every wake-up is within one overshoot of its own deadline: the error never accumulates
    assert max(clock.lateness) <= 0.004 + 1e-9
    assert clock.now() - deadlines[-1] <= 0.004 + 1e-9
    assert clock.missed == 0


def test_a_wake_up_up_to_the_spin_late_is_on_time():
    """Sleeps that overshoot by up to 0.4 ms end before the deadline: the clock spins the rest, so every cycle
    starts within a few clock reads of it."""
    fake = FakeTime(seed=4, max_overshoot_s=0.0004)
    clock = RealTimeClock(0.01, monotonic=fake.monotonic)
    for _ in range(1000):
        clock.wait_next(fake.sleep)
    assert max(clock.lateness) < 1e-5 and fake.sleeps == 1000


def test_a_stall_is_counted_as_missed_cycles_and_the_schedule_resumes_on_the_grid():
    fake = FakeTime(seed=1, max_overshoot_s=0.0)
    clock = RealTimeClock(0.01, monotonic=fake.monotonic)
    clock.wait_next(fake.sleep)
    fake.t += 0.055  # the process was stopped for 55 ms
    t = clock.wait_next(fake.sleep)
    # deadlines 20..60 ms have passed: 20..50 ms are skipped, 60 ms is served 5 ms late
    assert clock.missed == 4
    assert t == clock.deadline(6)
    assert abs(t / 0.01 - round(t / 0.01)) < 1e-9


def test_idle_work_that_overruns_past_the_next_deadline_misses_that_cycle():
    """The wait's idle work (pumping the ports, a garbage collection) takes 16.3 ms in a 10 ms cycle: the wake-up
    is 16.3 ms late, so the deadline 10 ms after it has passed unserved (missed), and the next cycle is on the
    grid. Wake-ups 0.5, 3, 7 and 9 ms late are late, not missed."""
    fake = FakeTime(seed=1, max_overshoot_s=0.0)
    clock = RealTimeClock(0.01, monotonic=fake.monotonic)
    lateness = iter([0.0005, 0.003, 0.007, 0.009, 0.0163])

    def idle(timeout_s: float) -> None:   # given until SPIN_S before the deadline, it ends this late after it
        fake.t += timeout_s + SPIN_S + next(lateness)

    served = [clock.wait_next(idle) for _ in range(5)]
    assert clock.missed == 1 and served[-1] == clock.deadline(6)
    assert clock.late_counts() == {"late_over_1ms": 4, "late_over_5ms": 3, "late_over_10ms": 1}
    assert max(clock.lateness) == pytest.approx(0.0163, abs=1e-5)


def test_real_monotonic_clock_stays_on_schedule():
    clock = RealTimeClock(0.002)
    for _ in range(250):
        last = clock.wait_next(time.sleep)
    # 0.5 s of 2 ms cycles: the final deadline is exactly on the grid and the clock is not behind it by a cycle
    assert last == clock.deadline(250 + clock.missed)
    assert clock.now() - last < 0.5   # (how late it wakes is the machine's: `bench` measures it)
