"""The runner's real-time mode: what a first use costs is paid before the schedule starts; the cycles run under
SCHED_FIFO."""

import os
import time

from cranehil.dbc import MACHINE_DBC, RIG_DBC
from cranehil.dbc.codec import Codec, bus_codecs
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import needs_fifo, private_ports


class SlowStart(Node):
    """A node whose first step takes 60 ms (six cycles), as a first call into compiled code can."""

    def __init__(self, codecs):
        super().__init__("SlowStart", codecs)
        self.steps: list[float] = []

    def step(self, now: float) -> None:
        if not self.steps:
            time.sleep(0.06)
        self.steps.append(now)


def test_a_slow_first_cycle_is_start_up_not_missed_cycles():
    node = SlowStart(bus_codecs())
    stats = LocalRunner([node], private_ports(), node.period_s).run_realtime(0.2)
    assert stats.missed_cycles == 0
    assert node.steps[:3] == [0.0, 0.01, 0.02] and len(node.steps) == stats.ticks == 21


class Lazy(Node):
    """Notes, at its first step, the messages of its codecs whose encoder or decoder is still to be built."""

    def __init__(self, codecs):
        super().__init__("Lazy", codecs)
        self.lazy: list[str] | None = None

    def step(self, now: float) -> None:
        if self.lazy is None:
            self.lazy = [spec.name for codec in self.codecs.values() for spec in codec.messages.values()
                         if hasattr(spec.encoder, "compile_now") or hasattr(spec.decoder, "compile_now")]


def test_a_real_time_run_builds_every_codec_before_its_first_cycle():
    """On codecs of its own (the process-wide ones may be built already by other tests)."""
    codecs = {"machine": Codec.load(MACHINE_DBC, "machine"), "rig": Codec.load(RIG_DBC, "rig")}
    node = Lazy(codecs)
    assert hasattr(codecs["rig"].message("PlantTool").encoder, "compile_now")   # lazy to begin with
    LocalRunner([node], private_ports(), node.period_s).run_realtime(0.0)
    assert node.lazy == []


class Policy(Node):
    """Notes the scheduling policy its steps run under."""

    def __init__(self, codecs):
        super().__init__("Policy", codecs)
        self.policies: set[int] = set()

    def step(self, now: float) -> None:
        if now > 0:   # the first cycle is the start-up's, at ordinary priority
            self.policies.add(os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0))


@needs_fifo
def test_real_time_cycles_run_under_sched_fifo():
    node = Policy(bus_codecs())
    LocalRunner([node], private_ports(), node.period_s).run_realtime(0.05)
    assert node.policies == {os.SCHED_FIFO} and os.sched_getscheduler(0) == os.SCHED_OTHER
