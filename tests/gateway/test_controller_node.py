"""Controller supervision on the bus: stale sensors stop every valve at once; releasing the dead-man ramps to a stop."""

import itertools

import pytest

from cranehil.dbc import dm1
from cranehil.gateway.controller_node import MODE_COORDINATED, MODE_FAULT, ControllerNode
from cranehil.model.crane import load_crane
from cranehil.rig.scenario import CRANE_DIR
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS, private_ports

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
POSE = {"SlewAngle": 0.0, "ShoulderAngle": 0.5, "ElbowAngle": -0.6, "ExtensionLength": 3.0}


class Sensors(Node):
    """Publishes a fixed pose from the sensor addresses until `stop_s`."""

    def __init__(self, stop_s: float):
        super().__init__("Plant", CODECS)
        addr = CODECS["machine"].node_addresses
        for msg, src in (("SlewAngle", "SlewSensor"), ("ShoulderAngle", "ShoulderSensor"),
                         ("ElbowAngle", "ElbowSensor"), ("ExtensionLength", "LengthSensor")):
            self.every("machine", msg, lambda now, m=msg: {m: POSE[m], "SensorStatus": 0} if now < stop_s else None,
                       source=addr[src])


class Operator(Node):
    def __init__(self, release_s: float):
        super().__init__("Operator", CODECS, 0x28)
        self.release_s = release_s
        self.every("machine", "OperatorCommand", lambda now: {
            "ToolVelocityX": 0.1, "ToolVelocityY": 0.0, "SlewRate": 0.0, "ShoulderThumbwheel": 0, "Mode": 2,
            "DeadMan": 1 if now < self.release_s else 0})
        self.avc = {n: self.subscribe("machine", f"AuxValveCommand_{n}") for n in range(4)}
        self.dm1 = self.subscribe("machine", "DM1")


def run(sensor_stop_s, release_s, duration_s):
    ctrl = ControllerNode(CRANE, CODECS)
    op = Operator(release_s)
    trace = []

    def sample():
        trace.append((ctrl.now, ctrl.mode, ctrl.ramp.vx, {n: s.values and s.values["ValveState"]
                                                          for n, s in op.avc.items()}))
        return False

    runner = LocalRunner([Sensors(sensor_stop_s), op, ctrl], private_ports(), 0.01,
                         clock_node=Node("RigClock", CODECS))
    runner.run_lockstep(duration_s, sample)
    return ctrl, op, trace


def test_stale_sensors_block_all_valves_within_the_staleness_time_and_raise_dm1():
    ctrl, op, trace = run(sensor_stop_s=1.0, release_s=10.0, duration_s=1.4)
    moving = [t for t, mode, vx, _ in trace if mode == MODE_COORDINATED and vx > 0]
    assert moving and min(moving) < 0.2
    fault = min(t for t, mode, _, _ in trace if mode == MODE_FAULT)
    # last sensor frame sent at 0.98 s, seen a tick later; stale after 3 x 20 ms, checked every 20 ms
    last_rx = 0.99
    assert last_rx + 0.06 < fault <= last_rx + 0.06 + ctrl.period_s + 1e-9
    for t, _, _, states in trace:
        if t > fault + 0.03:
            assert set(states.values()) == {0}, t
    assert dm1.dtc_of(op.dm1.values) == dm1.Dtc(dm1.SPN_SENSOR, dm1.FMI_UPDATE_RATE, 1)


def test_dead_man_release_ramps_to_a_stop():
    _ctrl, _op, trace = run(sensor_stop_s=10.0, release_s=1.0, duration_s=2.0)
    speeds = [(t, vx) for t, _, vx, _ in trace]
    at_release = max(vx for t, vx in speeds if t <= 1.02)
    assert at_release == pytest.approx(0.1)
    after = [vx for t, vx in speeds if t > 1.02]
    assert all(b <= a for a, b in itertools.pairwise(after)) and after[-1] == 0.0
    decel_time = min(t for t, vx in speeds if t > 1.0 and vx == 0.0) - 1.0
    assert decel_time == pytest.approx(0.1 / 0.25, abs=0.05)
