"""Path metrics against geometry and kinematics worked by hand: the distance to a polyline, the set-point ramp's
trajectory in closed form, a leg's direction, heading and progress; a crane that does not move fails them."""

import math

import pytest

from cranehil.rig.operator.path_metrics import (
    ErrorStats,
    LegCheck,
    PathError,
    ReferenceTrajectory,
    distance_to_polyline,
    leg_metrics,
)

SQUARE = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]


@pytest.mark.parametrize(("point", "distance"), [((0.5, 0.2), 0.2), ((1.3, 0.5), 0.3), ((-0.3, -0.4), 0.5),
                                                 ((2.0, 2.0), math.sqrt(2.0)), ((0.9, 0.1), 0.1)])
def test_distance_to_a_polyline_is_to_its_nearest_segment(point, distance):
    assert distance_to_polyline(*point, SQUARE) == pytest.approx(distance)


def test_path_error_rms_and_max():
    err = PathError(points=SQUARE)
    for y in (0.1, -0.3, 0.0):
        err.add_point(0.5, y)
    assert (err.rms_m, err.max_m) == (pytest.approx(math.sqrt((0.01 + 0.09) / 3)), pytest.approx(0.3))


def test_the_reference_ramps_as_the_closed_form_of_a_constant_acceleration():
    """v = 0.1 m/s asked at 1 Hz: t_r = 6/ω = 0.955 s, a = v/t_r; x = a t²/2 while ramping, v (t − t_r/2) after."""
    v, dt = 0.1, 0.001
    ref = ReferenceTrajectory(0.0, 0.0, max_accel_m_s2=1.0)
    ref.start_motion(v, 1.0)
    t_r = 6.0 / (2.0 * math.pi)
    xs = [ref.advance(v, 0.0, dt)[0] for _ in range(3000)]
    for t in (0.3, 0.9, 2.0, 3.0):
        want = v / t_r * t * t / 2 if t < t_r else v * (t - t_r / 2)
        assert xs[round(t / dt) - 1] == pytest.approx(want, abs=2e-4)
    for _ in range(3000):   # the stop takes a ramp too: it ends v·t_r/2 beyond where a step stop would
        ref.advance(0.0, 0.0, dt)
    assert ref.x == pytest.approx(v * 3.0, abs=2e-4)


def test_the_acceleration_cap_bounds_the_ramp():
    ref = ReferenceTrajectory(0.0, 0.0, max_accel_m_s2=0.05)
    ref.start_motion(0.3, 5.0)   # the ramp rule alone would allow 0.3 / 0.19 = 1.6 m/s²
    ref.advance(0.3, 0.0, 0.1)
    assert ref.vx == pytest.approx(0.005)


def test_a_leg_driven_off_its_direction_shows_in_the_direction_the_heading_and_the_progress():
    leg = LegCheck((0.0, 0.0), (1.0, 0.0), 1.0)
    turned = math.radians(10.0)
    for k in range(1, 101):   # a straight run 10° off the leg, 0.9 m long
        leg.add(0.009 * k * math.cos(turned), 0.009 * k * math.sin(turned))
    assert leg.direction_error_deg == pytest.approx(10.0)
    assert leg.heading_error_deg == pytest.approx(10.0)
    assert leg.progress == pytest.approx(0.9 * math.cos(turned))


def test_a_crane_that_did_not_move_fails_every_leg_metric():
    legs = [LegCheck((0.0, 0.0), (0.0, 1.0), 0.5)]
    for _ in range(100):
        legs[0].add(0.0, 0.0)
    metrics = leg_metrics(legs)
    assert metrics["leg_shortfall_max"] == 1.0
    assert metrics["direction_error_max_deg"] == math.inf and metrics["heading_error_max_deg"] == math.inf


def test_tracking_is_the_distance_at_the_same_instant():
    tr = ErrorStats()
    for e in (0.01, 0.03):
        tr.add(e)
    assert (tr.rms_m, tr.max_m) == (pytest.approx(math.sqrt(0.0005)), 0.03)
