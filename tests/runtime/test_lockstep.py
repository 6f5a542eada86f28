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
    def __init__(self):
        super().__init__()
        self.timed = []
        self.angle.handler = lambda d, now: self.timed.append((now, d))


def test_frames_sent_in_a_tick_are_seen_in_the_next():
    ports = private_ports()
    plant, ctrl = Plant(), Controller()
    runner = LocalRunner([ctrl, plant], ports, 0.01, clock_node=Node("RigClock", CODECS))
    stats = runner.run_lockstep(0.5)
    assert stats.ticks == 51
    # the plant sends its angle (= its time) every 20 ms; the controller gets each one tick later ...
    seen = [(round(ctrl_now, 2), d.values["ShoulderAngle"]) for ctrl_now, d in ctrl.timed]
    assert seen[:-1] == [(pytest.approx(t + 0.01), pytest.approx(t)) for t in [k * 0.02 for k in range(25)]]
    # ... and the frames of the last tick after it, as every frame (so a recording shows when each was heard)
    assert seen[-1] == (pytest.approx(0.51), pytest.approx(0.5))


def test_silent_participant_is_named():
    ports = private_ports()
    runner = LocalRunner([Controller()], ports, 0.01, clock_node=Node("RigClock", CODECS),
                         remote_participants=("Recorder",), ack_timeout_s=0.2)
    with pytest.raises(LockstepTimeout, match=r"no acknowledgement of tick 0 from Recorder within 0.2 s"):
        runner.run_lockstep(1.0)


def test_a_run_in_one_process_hands_frames_over_as_lockstep_does():
    seen = {}
    for mode in ("lockstep", "in_process"):
        plant, ctrl = Plant(), Controller()
        clock = Node("RigClock", CODECS) if mode == "lockstep" else None
        runner = LocalRunner([ctrl, plant], private_ports(), 0.01, clock_node=clock)
        stats = runner.run_lockstep(0.5) if mode == "lockstep" else runner.run_in_process(0.5)
        assert stats.ticks == 51 and stats.sim_time_s == pytest.approx(0.5)
        seen[mode] = [(round(now, 6), d.values["ShoulderAngle"]) for now, d in ctrl.timed]
    assert seen["in_process"] == seen["lockstep"] and len(seen["lockstep"]) == 26


def test_a_local_node_without_a_tickack_takes_part_only_if_it_sends_nothing_counted():
    ports = private_ports()
    watcher = Listener()
    watcher.name = "Observer"   # no TickAck_Observer in rig.dbc: ticked, never acknowledging
    runner = LocalRunner([Plant(), watcher], ports, 0.01, clock_node=Node("RigClock", CODECS))
    assert runner.run_lockstep(0.1).ticks == 11 and watcher.angle.count > 0
    talker = Plant()
    talker.name = "Babbler"   # it sends the machine bus's own frames, which nobody could count
    runner = LocalRunner([talker], private_ports(), 0.01, clock_node=Node("RigClock", CODECS))
    with pytest.raises(RuntimeError, match="Babbler sent 1 machine-bus frames and has no TickAck_Babbler"):
        runner.run_lockstep(0.1)


def test_a_joined_node_that_does_not_answer_is_named_as_joined():
    runner = LocalRunner([Plant()], private_ports(), 0.01, clock_node=Node("RigClock", CODECS),
                         remote_participants=("Controller",), ack_timeout_s=0.2, joined=("Controller",))
    with pytest.raises(LockstepTimeout, match=r"from Controller within 0.2 s \(Controller: joined from outside the "
                                              r"rig, must answer every Tick with TickAck_Controller"):
        runner.run_lockstep(0.1)
