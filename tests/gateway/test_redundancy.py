"""Redundancy strategies: every one makes the commanded tool-centre velocity; the null space does its job."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cranehil.dbc.vocabulary import Strategy
from cranehil.gateway.redundancy import SINGULAR_SIGMA, Limits, force_gradient, limit_gradient, resolve
from cranehil.model.kinematics import jacobian

L1 = 3.2
LIMITS = Limits(np.array([math.radians(-10), math.radians(-150), 2.0]),
                np.array([math.radians(80), math.radians(-20), 7.0]), np.array([0.05, 0.1, 0.2]))
GAINS = np.array([0.38, 0.25, 1.0])


def forces(q):
    """A static force model: gravity torque of a 400 kg tip load over each lever (N)."""
    a, b, l2 = q
    x_tip = L1 * math.cos(a) + l2 * math.cos(a + b)
    return np.array([400 * 9.81 * x_tip / 0.38, 400 * 9.81 * l2 * math.cos(a + b) / 0.25,
                     400 * 9.81 * math.sin(a + b)])


configs = st.tuples(st.floats(-0.1, 1.3), st.floats(-2.5, -0.4), st.floats(2.2, 6.8))
velocities = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))


@settings(max_examples=60, deadline=None)
@given(configs, velocities, st.sampled_from(list(Strategy)), st.floats(-0.05, 0.05))
def test_every_strategy_makes_the_commanded_tool_velocity(q, v, strategy, thumb):
    q, v = np.array(q), np.array(v)
    rates = resolve(strategy, L1, q, v, LIMITS, shoulder_rate=thumb, gains=GAINS, forces=forces,
                    force_max=2e5)
    assert np.all(np.isfinite(rates))
    assert jacobian(L1, *q) @ rates == pytest.approx(v, abs=1e-6)
    if strategy == Strategy.ManualShoulder:
        assert rates[0] == thumb


def test_elbow_extension_locks_the_shoulder_until_a_limit_is_near():
    q = np.array([0.5, -1.0, 4.0])
    assert resolve(Strategy.ElbowExtension, L1, q, np.array([0.1, 0.0]), LIMITS)[0] == 0.0
    near = np.array([0.5, LIMITS.lo[1] + 0.05, 4.0])  # elbow 0.05 rad from its lower stop
    j = jacobian(L1, *near)
    v = j[:, 1] * -0.05  # a motion the elbow alone would make by folding further
    rates = resolve(Strategy.ElbowExtension, L1, near, v, LIMITS)
    assert rates[0] != 0.0 and rates[1] > -0.05


def test_the_null_space_moves_no_tool_centre_and_lowers_the_limit_objective():
    q = np.array([1.2, -0.5, 6.5])  # near the shoulder's and the elbow's upper limits
    rates = resolve(Strategy.MinNormJoint, L1, q, np.zeros(2), LIMITS)
    assert jacobian(L1, *q) @ rates == pytest.approx([0.0, 0.0], abs=1e-12)
    assert float(limit_gradient(q, LIMITS, 15.0) @ rates) < 0  # H falls: away from the limits


def test_minimum_force_moves_towards_lower_cylinder_forces():
    q = np.array([0.3, -0.6, 5.0])
    rates = resolve(Strategy.MinForce, L1, q, np.zeros(2), LIMITS, forces=forces, force_max=2e5)
    assert float(force_gradient(q, forces, 2e5) @ rates) < 0


def test_near_singular_configuration_gives_bounded_rates_in_the_right_direction():
    q = np.array([0.3, -0.5, 0.02])  # extension almost zero: the elbow-extension pair is nearly singular
    v = np.array([0.1, 0.1])
    assert np.linalg.svd(jacobian(L1, *q)[:, 1:], compute_uv=False)[-1] < SINGULAR_SIGMA
    for strategy in Strategy:
        rates = resolve(strategy, L1, q, v, LIMITS, gains=GAINS, forces=forces, force_max=2e5)
        made = jacobian(L1, *q) @ rates
        assert np.all(np.isfinite(rates)) and np.max(np.abs(rates)) < 5.0, strategy
        if strategy != Strategy.ManualShoulder:  # with the shoulder prescribed, a folded-in jib cannot steer
            assert made @ v / (np.linalg.norm(made) * np.linalg.norm(v)) > 0.9, strategy
