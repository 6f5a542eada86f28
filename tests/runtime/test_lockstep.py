"""Lockstep: one-tick transport delay, counted machine frames, and the silent-participant error."""

import pytest

from cranehil.runtime.lockstep import LockstepTimeout
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner

from .helpers import CODECS, private_ports
from .test_node import Listener, Sensor


class Plant(Sensor):
    def __init__(self):
        super().__init__()
        self.name = "Plant"

    def step(self, now):
        self.angle = round(now, 2)


class Controller(Listener):
    pass


def test_frames_sent_in_a_tick_are_seen_in_the_next():
    ports = private_ports()
    plant, ctrl = Plant(), Controller()
    runner = LocalRunner([ctrl, plant], ports, 0.01, clock_node=Node("RigClock", CODECS))
    stats = runner.run_lockstep(0.5)
    assert stats.ticks == 51
    # the plant sends its angle (= its time) every 20 ms; the controller holds the one sent a tick earlier
    assert ctrl.angle.rx_time == pytest.approx(0.49)
    assert ctrl.angle.values["ShoulderAngle"] == pytest.approx(0.48)


def test_silent_participant_is_named():
    ports = private_ports()
    runner = LocalRunner([Controller()], ports, 0.01, clock_node=Node("RigClock", CODECS),
                         remote_participants=("Recorder",), ack_timeout_s=0.2)
    with pytest.raises(LockstepTimeout, match=r"no acknowledgement of tick 0 from Recorder within 0.2 s"):
        runner.run_lockstep(1.0)
