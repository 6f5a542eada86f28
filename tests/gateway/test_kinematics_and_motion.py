"""Resolved-motion math: Jacobian against finite differences, elbow-extension rates, flow sharing, ramps."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cranehil.gateway.flow_sharing import sharing_factor
from cranehil.gateway.setpoint import MIN_RAMP_TIME_S, VelocityRamp, ramp_time_s
from cranehil.model.kinematics import forward, inverse_fixed_shoulder, jacobian

L1 = 3.2
angles = st.floats(-math.pi / 2, math.pi / 2)
elbows = st.floats(-2.7, -0.3)
lengths = st.floats(2.0, 7.0)


@given(angles, elbows, lengths)
def test_jacobian_matches_finite_differences(a, b, l2):
    j = jacobian(L1, a, b, l2)
    h = 1e-6
    q = np.array([a, b, l2])
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = h
        fd = (np.array(forward(L1, *(q + dq))) - np.array(forward(L1, *(q - dq)))) / (2 * h)
        assert np.allclose(j[:, i], fd, atol=1e-6)


def test_inverse_kinematics_round_trip():
    b, l2 = inverse_fixed_shoulder(L1, 0.5, 5.0, 1.0)
    assert forward(L1, 0.5, b, l2) == pytest.approx((5.0, 1.0))


@given(st.dictionaries(st.sampled_from(["shoulder", "elbow", "extension", "slew"]),
                       st.floats(-1e-3, 1e-3), min_size=1))
def test_flow_sharing_keeps_direction_and_respects_pump_and_sections(demands):
    rated = dict.fromkeys(demands, 4.17e-4)
    pump = 5e-4
    k = sharing_factor(demands, rated, pump, headroom=1.0)
    assert 0 < k <= 1
    scaled = {j: q * k for j, q in demands.items()}
    assert sum(abs(q) for q in scaled.values()) <= pump * (1 + 1e-9)
    assert all(abs(q) <= rated[j] * (1 + 1e-9) for j, q in scaled.items())
    if k < 1:  # the limit binds: either the pump or one section is exactly full
        full = [abs(sum(abs(q) for q in scaled.values()) - pump) < 1e-12] + [
            abs(abs(q) - rated[j]) < 1e-12 for j, q in scaled.items()]
        assert any(full)
    assert sharing_factor(demands, rated, pump) <= k  # the default keeps headroom for the feedback


def test_the_feedback_of_a_lagging_joint_is_served_first_and_a_leading_ones_costs_nothing():
    demands, rated, pump = {"elbow": 2e-4, "extension": 2e-4}, {"elbow": 4e-4, "extension": 4e-4}, 5e-4
    assert sharing_factor(demands, rated, pump, headroom=1.0) == 1.0
    lagging = sharing_factor(demands, rated, pump, {"extension": 3e-4}, headroom=1.0)
    assert lagging == pytest.approx((5e-4 - 3e-4) / 4e-4)   # what the pump has left, shared by the feed-forward
    leading = sharing_factor(demands, rated, pump, {"extension": -1e-4}, headroom=1.0)
    assert leading == 1.0   # it asks for less oil, not more
    assert sharing_factor({"elbow": 0.0}, rated, pump, {"elbow": 9e-4}) == 1.0   # nothing to scale: no 0/0


def run_ramp(ramp: VelocityRamp, command: tuple[float, float], cycles: int, ramp_s) -> list[tuple[float, float]]:
    """`ramp_s`: the ramp time (s), or a function of the cycle's index."""
    pick = ramp_s if callable(ramp_s) else (lambda _: ramp_s)
    return [ramp.update(*command, pick(i)) for i in range(cycles)]


def test_a_velocity_step_becomes_a_straight_linear_ramp_over_the_ramp_time():
    ramp, dt, t_r = VelocityRamp(0.02), 0.02, 0.4
    out = run_ramp(ramp, (0.3, 0.4), 100, t_r)
    speeds = [math.hypot(*v) for v in out]
    acc = [(b - a) / dt for a, b in itertools.pairwise([0.0, *speeds])]
    assert max(acc) == pytest.approx(0.5 / t_r) and min(acc) > -1e-9   # |a| = v/t_r (Bak & Hansen), no overshoot
    assert speeds[round(t_r / dt) - 2] < 0.5 - 1e-6 and speeds[round(t_r / dt)] == pytest.approx(0.5)
    assert all(abs(vx * 0.4 - vy * 0.3) < 1e-12 for vx, vy in out)   # the direction is kept while ramping
    assert ramp_time_s(1.0) == pytest.approx(6 / (2 * math.pi))  # t_r = 6/ω_n
    assert ramp_time_s(0.5) == pytest.approx(2 * ramp_time_s(1.0))
    assert ramp_time_s(0.0) == ramp_time_s(100.0) == MIN_RAMP_TIME_S


def test_the_ramp_keeps_the_commanded_stroke_while_the_ramp_time_changes():
    """0.1 m/s for 20 s is 2 m whatever the ramp did: the line scenario's estimate takes t_r from 0.29 s at the
    start to 0.43 s at the far end, where a rate limiter on the live t_r runs 7 mm long (and the way back 7 mm
    short), so out-and-back strokes crept outwards 1.4 cm a round trip."""
    dt, moving, stopped = 0.02, 1000, 100
    for start, end in ((0.29, 0.43), (0.43, 0.29)):
        ramp = VelocityRamp(dt)
        ramp_s = lambda i, a=start, b=end: a + (b - a) * min(i / moving, 1.0)   # noqa: E731
        out = run_ramp(ramp, (0.1, 0.0), moving, ramp_s)
        out += [ramp.update(0.0, 0.0, ramp_s(moving + i)) for i in range(stopped)]
        assert sum(vx for vx, _ in out) * dt == pytest.approx(2.0, abs=1e-9)
        assert ramp.stopped and out[-1] == (0.0, 0.0)   # at rest, exactly, once the window has passed
        steepest = max(abs(b[0] - a[0]) for a, b in itertools.pairwise(out)) / dt
        assert steepest <= 0.1 / min(start, end) * 1.06   # |a| ≤ v/t_r; a shrinking window adds a few %


def test_a_reversal_is_not_a_stop_and_a_stroke_is_kept_whatever_the_window_does_while_stopping():
    """Through a reversal the velocity passes zero (exactly, with an even window) without the crane being at rest;
    and a window that shrinks during the stop still ends the reference on the commanded point."""
    dt = 0.02
    ramp = VelocityRamp(dt)
    out = run_ramp(ramp, (0.1, 0.0), 100, 0.4) + run_ramp(ramp, (-0.1, 0.0), 10, 0.4)
    assert any(vx == 0.0 for vx, _ in out[100:]) and not ramp.stopped   # zero speed mid-blend: still moving
    out += run_ramp(ramp, (0.0, 0.0), 40, 0.4)
    assert sum(vx for vx, _ in out) * dt == pytest.approx(0.1 * 100 * dt - 0.1 * 10 * dt, abs=1e-9)
    assert ramp.stopped
    ramp = VelocityRamp(dt)
    out = run_ramp(ramp, (0.2, 0.0), 100, 0.5)
    out += run_ramp(ramp, (0.0, 0.0), 40, lambda i: max(0.5 - 0.05 * i, 0.1))   # t_r falls 0.5 -> 0.1 s
    assert sum(vx for vx, _ in out) * dt == pytest.approx(0.4, abs=1e-9) and ramp.stopped
