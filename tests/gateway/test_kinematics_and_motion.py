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


def test_ramp_keeps_direction_and_bounds_acceleration():
    ramp = VelocityRamp(0.2)
    out = [ramp.update(0.3, 0.4, 0.02) for _ in range(200)]
    acc = [math.hypot(b[0] - a[0], b[1] - a[1]) / 0.02 for a, b in itertools.pairwise(out)]
    assert max(acc) <= 0.2 + 1e-9
    assert all(abs(vx * 0.4 - vy * 0.3) < 1e-12 for vx, vy in out)
    assert out[-1] == pytest.approx((0.3, 0.4))
    assert ramp_time_s(1.0) == pytest.approx(6 / (2 * math.pi))  # t_r = 6/ω_n
    assert ramp_time_s(0.5) == pytest.approx(2 * ramp_time_s(1.0))
    assert ramp_time_s(0.0) == ramp_time_s(100.0) == MIN_RAMP_TIME_S
