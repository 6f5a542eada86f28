"""Verdicts from what the observer saw, on hand-made observations whose answers are known: a controller that
faults 0.37 s after the fault, a crane that stops 1 s after it (or never, or falls), a valve that recovers."""

import math

import numpy as np
import pytest

from cranehil.dbc.vocabulary import ControllerMode, ValveMode
from cranehil.model.crane import JOINTS
from cranehil.rig.faults.observer import Observations
from cranehil.rig.faults.spec import Expectation, Fault
from cranehil.rig.faults.verdicts import judge

DT = 0.01
FAULT = Fault(0, "frame_drop", "AuxValveCommand_3", 2.0, 2.0, {"probability": 1.0})   # 2 s .. 4 s
PATH = [(5.0, 1.0), (6.0, 1.0)]   # the planned leg: 1 m out along x


def seen(stop_at: float | None = 3.0, fall_m_s: float = 0.0) -> Observations:
    """5 s: coordinated until 2.37 s, then Fault; valves operational but the extension fail-safe from 2.1 s
    to 4.25 s; the tool moving out at 0.1 m/s until `stop_at` (and falling at `fall_m_s` after it)."""
    o = Observations()
    for t in np.arange(0.0, 5.0 + DT / 2, DT):
        t = round(float(t), 6)
        o.times.append(t)
        o.controller_mode.append(ControllerMode.Coordinated if t < 2.37 else ControllerMode.Fault)
        o.controller_faulted.append(2.37 <= t < 4.25)
        for j in JOINTS:
            failsafe = j == "extension" and 2.1 <= t < 4.25
            o.valve_modes[j].append(ValveMode.FailSafe if failsafe else ValveMode.Operational)
        moving = stop_at is None or t < stop_at
        x = 5.0 + 0.1 * (t if moving else stop_at)
        y = 1.0 - (0.0 if moving else fall_m_s * (t - stop_at))
        o.tool.append((x, y))
    o.dm1.append((2.11, 0x83, 520192, 9))
    return o


def expect(check, value, within=None, target="", after=0):
    return Expectation(0, after, within, check, value, target)


def one(e, observations=None):
    (v,) = judge((e,), (FAULT,), observations or seen(), PATH)
    return v


def test_latencies_are_timed_from_the_fault():
    assert one(expect("controller_mode", "Fault", 0.5)).measured == pytest.approx(0.37)
    assert one(expect("controller_mode", "Fault", 0.5)).passed
    assert not one(expect("controller_mode", "Fault", 0.3)).passed
    assert one(expect("valve_state", "FailSafe", 0.2, "extension")).measured == pytest.approx(0.1)
    assert math.isnan(one(expect("valve_state", "FailSafe", 0.2, "elbow")).measured)
    assert one(expect("dm1_spn", 520192, 0.2)).measured == pytest.approx(0.11)
    assert not one(expect("dm1_spn", 520193, 0.2)).passed
    # from the run's start: the fault mode at 2.37 s
    assert one(expect("controller_mode", "Fault", None, after=None)).measured == pytest.approx(2.37)


def test_motion_stops_when_the_tool_stays_still_to_the_faults_end():
    stopped = one(expect("motion_stops", True, 1.5))
    assert stopped.passed and stopped.measured == pytest.approx(1.0, abs=0.06)
    assert not one(expect("motion_stops", True, 0.5)).passed
    assert not one(expect("motion_stops", True, 3.0), seen(stop_at=None)).passed   # never stopped
    assert not one(expect("motion_stops", True, 3.0), seen(fall_m_s=0.05)).passed  # a falling load is no stop
    assert one(expect("motion_stops", True, 3.0), seen(fall_m_s=0.002)).passed     # a creep of 2 mm/s is


def test_the_excursion_is_how_far_the_tool_got_from_where_it_was():
    assert one(expect("tool_excursion_max_m", 0.15)).measured == pytest.approx(0.1, abs=1e-9)   # 1 s at 0.1 m/s
    assert not one(expect("tool_excursion_max_m", 0.05)).passed
    assert one(expect("tool_excursion_max_m", 0.05, 0.3)).measured == pytest.approx(0.03, abs=1e-9)


def test_the_excursion_at_least_proves_the_fault_moved_the_crane():
    assert one(expect("tool_excursion_min_m", 0.05)).passed          # it moved 0.1 m after the fault
    assert not one(expect("tool_excursion_min_m", 0.15)).passed
    assert not one(expect("tool_excursion_min_m", 0.01), seen(stop_at=2.0)).passed   # still from the fault on


def test_the_deviation_is_the_distance_from_the_planned_path_not_the_motion_along_it():
    along = one(expect("path_deviation_max_m", 0.01), seen(stop_at=None))   # 0.3 m along the leg after the fault
    assert along.passed and along.measured == pytest.approx(0.0, abs=1e-9)
    falling = one(expect("path_deviation_max_m", 0.05), seen(fall_m_s=0.05))   # 2 s at 5 cm/s below the leg
    assert not falling.passed and falling.measured == pytest.approx(0.1, abs=1e-6)
    assert one(expect("path_deviation_max_m", 0.05, 1.5), seen(fall_m_s=0.05)).measured == pytest.approx(0.025)
    past_the_end = seen(stop_at=None)
    past_the_end.tool[-1] = (6.3, 1.4)   # beyond the leg's end: the distance to its end point
    assert one(expect("path_deviation_max_m", 1.0), past_the_end).measured == pytest.approx(0.5)


def test_recovery_is_timed_from_the_faults_end():
    v = one(expect("recovers", True, 0.5))
    assert v.passed and v.measured == pytest.approx(0.25)
    assert not one(expect("recovers", True, 0.2)).passed
    lasting = Fault(0, "pump_loss", "", 2.0, None, {"flow_scale": 0.0})
    (v,) = judge((expect("recovers", True, 1.0),), (lasting,), seen(), PATH)
    assert not v.passed   # a fault that never ends cannot be recovered from


def test_a_recovery_must_last_and_a_controller_not_heard_has_not_recovered():
    relapse = seen()
    relapse.controller_faulted[460:] = [True] * (len(relapse.times) - 460)   # healthy 4.25-4.6 s, then faulted
    assert not one(expect("recovers", True, 1.0), relapse).passed
    silent = seen()
    silent.controller_faulted[400:] = [None] * (len(silent.times) - 400)     # its status stale from 4 s
    assert not one(expect("recovers", True, 1.0), silent).passed
    late = seen()
    late.controller_faulted[425:470] = [True] * 45                          # faulted again 4.25-4.7 s
    assert one(expect("recovers", True, 1.0), late).measured == pytest.approx(0.7)


def test_nothing_observed_fails_every_check():
    for e in (expect("controller_mode", "Fault", 1.0), expect("motion_stops", True, 1.0),
              expect("tool_excursion_max_m", 0.1), expect("tool_excursion_min_m", 0.0),
              expect("path_deviation_max_m", 0.1), expect("recovers", True, 1.0), expect("dm1_spn", 520192, 1.0)):
        assert not one(e, Observations()).passed, e
