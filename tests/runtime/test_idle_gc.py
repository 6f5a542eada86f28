"""Real-time runs collect garbage only in a cycle's wait (young generations once a cycle, every generation every
so many), or in the cycle when its waits never come."""

import gc
import time
import weakref

from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.model.crane import load_crane
from cranehil.runtime.idle_gc import FORCED_COUNT, FULL_EVERY_CYCLES, MIN_SLACK_S, IdleCollector, collecting_when_idle
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS, private_ports


class Cycle:
    """An object in a reference cycle: only the collector frees it."""

    def __init__(self) -> None:
        self.me = self


def test_automatic_collection_is_off_inside_and_restored_after():
    assert gc.isenabled()
    with collecting_when_idle():
        assert not gc.isenabled()
    assert gc.isenabled()
    gc.disable()
    try:
        with collecting_when_idle():
            pass
        assert not gc.isenabled()   # it was off before: it stays off
    finally:
        gc.enable()


def test_a_cycle_with_slack_collects_its_garbage_once():
    with collecting_when_idle() as collector:
        garbage = weakref.ref(Cycle())
        assert garbage() is not None   # nothing collects it on its own here
        assert not collector.collect_if(1.0)   # no cycle begun: nothing to do
        collector.new_cycle()
        assert not collector.collect_if(MIN_SLACK_S * 0.9)   # too little of the wait left
        assert collector.collect_if(MIN_SLACK_S)
        assert garbage() is None
        assert not collector.collect_if(1.0)   # once a cycle
    assert collector.collections == 1


def test_the_old_generation_is_collected_every_so_many_cycles():
    """Garbage that outlived two young collections (in the old generation) goes at the full collection."""
    with collecting_when_idle() as collector:
        kept = Cycle()
        gc.collect(1)   # it survives into generation 2, and becomes garbage there
        old = weakref.ref(kept)
        del kept
        for _ in range(FULL_EVERY_CYCLES - 1):
            collector.new_cycle()
            collector.collect_if(1.0)
        assert old() is not None
        collector.new_cycle()
        collector.collect_if(1.0)
        assert old() is None


def test_an_always_late_run_still_collects_once_the_garbage_piles_up():
    with collecting_when_idle() as collector:
        gc.collect()
        collector.forced()
        assert collector.collections == 0
        piled = [Cycle() for _ in range(FORCED_COUNT)]
        del piled
        collector.forced()
        assert collector.collections == 1 and gc.get_count()[0] < FORCED_COUNT


def test_two_runs_at_once_restore_collection_when_the_last_ends():
    with collecting_when_idle():
        with collecting_when_idle():
            pass
        assert not gc.isenabled()   # the other run still goes
    assert gc.isenabled()


def test_a_real_time_run_collects_only_in_its_waits(monkeypatch):
    """Fifty of a valve's 10 ms cycles: every collection between the first and the last is one of the idle ones
    (generation 1, one in most cycles), none an automatic pass."""
    valve = ValveNode(load_crane("hmf680").joint("shoulder"), ValveSettings(1, 0x81), CODECS)
    state = {"ticks": 0, "idle": False}
    automatic, idle = [], []

    def seen(phase, info):
        if phase == "start" and 0 < state["ticks"] < 50:
            (idle if state["idle"] else automatic).append(info["generation"])

    def until():
        state["ticks"] += 1
        garbage = [Cycle() for _ in range(2000)]   # a busy node's cycles (python's threshold is 700 objects)
        del garbage
        return state["ticks"] >= 50

    real = IdleCollector.collect_if

    def marked(self, slack_s):
        state["idle"] = True
        try:
            return real(self, slack_s)
        finally:
            state["idle"] = False

    monkeypatch.setattr(IdleCollector, "collect_if", marked)
    gc.callbacks.append(seen)
    try:
        LocalRunner([valve], private_ports(), valve.period_s).run_realtime(10.0, until)
    finally:
        gc.callbacks.remove(seen)
    assert automatic == [] and set(idle) == {1} and len(idle) >= 40   # (a full one comes every 1000)


class Overloaded(Node):
    """A node whose every step takes longer than its 10 ms period and leaves 20 000 objects of cyclic garbage."""

    def __init__(self, codecs):
        super().__init__("Overloaded", codecs)

    def step(self, now: float) -> None:
        garbage = [Cycle() for _ in range(20_000)]
        del garbage
        time.sleep(0.012)


def test_a_run_whose_cycles_are_always_late_still_collects():
    """Ten cycles of 12 ms: their waits never come, yet the garbage is collected during the run."""
    node = Overloaded(CODECS)
    ticks, collections = [0], []

    def seen(phase, info):
        if phase == "start" and 0 < ticks[0] < 10:
            collections.append(info["generation"])

    def until():
        ticks[0] += 1
        return ticks[0] >= 10

    gc.callbacks.append(seen)
    try:
        stats = LocalRunner([node], private_ports(), node.period_s).run_realtime(10.0, until)
    finally:
        gc.callbacks.remove(seen)
    assert stats.missed_cycles > 0 and len(collections) >= 2
