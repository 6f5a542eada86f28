"""The mode machine's transitions, the sensor plausibility check and the manual levers, as plain state."""

import pytest

from cranehil.dbc.vocabulary import ControllerMode, OperatorMode, ValveMode
from cranehil.gateway import modes
from cranehil.gateway.manual import LeverRamp, lever_rate
from cranehil.gateway.supervision import SensorPlausibility, valve_faulted
from cranehil.model.crane import CRANE_DIR, load_crane

CRANE = load_crane(CRANE_DIR / "hmf680.toml")


def step(m, requested=OperatorMode.Coordinated, deadman=True, fault=False, at_rest=False):
    return m.update(modes.ModeInputs(requested, deadman, fault, at_rest))


def test_engaging_needs_the_dead_man_and_calibration_does_not():
    m = modes.ModeMachine()
    assert step(m, deadman=False) == ControllerMode.Off
    assert step(m) == ControllerMode.Coordinated and m.moving
    m = modes.ModeMachine()
    assert step(m, requested=OperatorMode.Calibration, deadman=False) == ControllerMode.Calibration and not m.moving
    assert step(m, requested=None) == ControllerMode.Off   # operator lost


@pytest.mark.parametrize("cause", [{"deadman": False}, {"requested": None}, {"requested": OperatorMode.Manual},
                                   {"requested": OperatorMode.Off}])
def test_leaving_a_motion_mode_stops_first(cause):
    m = modes.ModeMachine()
    step(m)
    assert step(m, **cause) == ControllerMode.Stopping and m.motion == ControllerMode.Coordinated
    assert step(m, **cause) == ControllerMode.Stopping            # still ramping
    assert step(m, **{**cause, "at_rest": True}) == ControllerMode.Off and m.motion == ControllerMode.Off


def test_a_fault_wins_at_once_and_latches_until_off_is_selected():
    m = modes.ModeMachine()
    step(m, requested=OperatorMode.Manual)
    assert step(m, requested=OperatorMode.Manual, fault=True) == ControllerMode.Fault and not m.moving
    assert step(m, requested=OperatorMode.Manual) == ControllerMode.Fault     # cleared, still latched
    assert step(m, requested=OperatorMode.Off, fault=True) == ControllerMode.Fault
    assert step(m, requested=OperatorMode.Off, deadman=False) == ControllerMode.Off
    assert step(m, requested=OperatorMode.Manual) == ControllerMode.Manual


def test_sensor_plausibility_range_and_rate():
    check = SensorPlausibility(-0.2, 1.4, 0.15, 1.0)
    assert check.check(0.5, 0.00) and check.check(0.505, 0.01)
    assert check.check(0.505, 0.01)                          # the same sample again is no rate
    assert not check.check(0.6, 0.02)                          # 9.5 rad/s
    assert not check.check(1.6, 5.0)                           # beyond the stop plus margin
    assert check.check(1.5, 6.0)                               # inside the margin


def test_valve_faults_that_stop_the_crane():
    ok = {"Mode": ValveMode.Operational, "FaultSpoolMonitor": 0, "FaultSensor": 0, "FaultCommandTimeout": 0,
          "FaultParameters": 1}
    assert not valve_faulted(ok)                               # defaults in use: a warning, not a stop
    assert valve_faulted({**ok, "Mode": ValveMode.FailSafe}) and valve_faulted({**ok, "Mode": ValveMode.Fault})
    assert valve_faulted({**ok, "FaultSpoolMonitor": 1}) and valve_faulted({**ok, "FaultCommandTimeout": 1})


def test_levers_ramp_a_full_stroke_per_ramp_time_and_become_rates():
    ramp = LeverRamp(("shoulder", "elbow"))
    for _ in range(25):
        out = ramp.update({"shoulder": 1.0, "elbow": -0.3}, 0.02, 1.0)
    assert out["shoulder"] == pytest.approx(0.5) and out["elbow"] == pytest.approx(-0.3)
    assert not ramp.at_rest
    for _ in range(50):
        ramp.update({}, 0.02, 1.0)
    assert ramp.at_rest
    spec = CRANE.joint("elbow")
    rate = lever_rate(spec, 0.5, -0.6)
    speed = rate * spec.geometry.gain(-0.6)
    assert speed * spec.areas.piston_m2 == pytest.approx(0.5 * spec.rated_flow_m3s)
