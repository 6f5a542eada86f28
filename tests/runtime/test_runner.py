"""The runner's real-time mode: what a first use costs is paid before the schedule starts; the cycles run under
SCHED_FIFO."""

import os
import time

import pytest

from cranehil.dbc.codec import bus_codecs
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import private_ports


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


def test_a_real_time_run_builds_every_codec_before_its_first_cycle():
    codecs = bus_codecs()
    node = SlowStart(codecs)
    LocalRunner([node], private_ports(), node.period_s).run_realtime(0.0)
    lazy = [spec.name for codec in codecs.values() for spec in codec.messages.values()
            if hasattr(spec.encoder, "build") or hasattr(spec.decoder, "build")]
    assert lazy == []


class Policy(Node):
    """Notes the scheduling policy its steps run under."""

    def __init__(self, codecs):
        super().__init__("Policy", codecs)
        self.policies: set[int] = set()

    def step(self, now: float) -> None:
        self.policies.add(os.sched_getscheduler(0))


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root or CAP_SYS_NICE (CI runs as root)")
def test_real_time_cycles_run_under_sched_fifo():
    node = Policy(bus_codecs())
    LocalRunner([node], private_ports(), node.period_s).run_realtime(0.05)
    assert node.policies == {os.SCHED_FIFO} and os.sched_getscheduler(0) == os.SCHED_OTHER
