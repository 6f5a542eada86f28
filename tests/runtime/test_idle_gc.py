"""Real-time runs collect garbage only in a cycle's wait: young generations, once a cycle, survivors frozen."""

import gc
import weakref

import pytest

from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.model.crane import load_crane
from cranehil.runtime.idle_gc import FORCED_COUNT, MIN_SLACK_S, IdleCollector, collecting_when_idle
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS, private_ports


class Cycle:
    """An object in a reference cycle: only the collector frees it."""

    def __init__(self) -> None:
        self.me = self


@pytest.fixture
def thawed():
    """The test's freezes undone after it (the suite's own objects stay collectable)."""
    yield
    gc.unfreeze()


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


def test_a_cycle_with_slack_collects_its_garbage_once_and_freezes_the_survivors(thawed):
    with collecting_when_idle() as collector:
        garbage = weakref.ref(Cycle())
        kept = Cycle()
        assert garbage() is not None   # nothing collects it on its own here
        assert not collector.collect_if(1.0)   # no cycle begun: nothing to do
        collector.new_cycle()
        frozen = gc.get_freeze_count()
        assert collector.collect_if(MIN_SLACK_S)
        assert garbage() is None and gc.get_freeze_count() > frozen
        assert not any(obj is kept for obj in gc.get_objects())   # frozen: out of every generation
        assert not collector.collect_if(1.0)   # once a cycle
    assert collector.collections == 1


def test_a_cycle_without_slack_waits_until_the_garbage_piles_up(thawed):
    with collecting_when_idle() as collector:
        collector.new_cycle()
        gc.collect()
        assert not collector.collect_if(MIN_SLACK_S * 0.9)
        piled = [Cycle() for _ in range(FORCED_COUNT)]
        del piled
        assert collector.collect_if(0.0)


def test_a_real_time_run_collects_only_in_its_waits(thawed, monkeypatch):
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
    assert automatic == [] and set(idle) == {1} and len(idle) >= 40
