"""The coupled joint model: its structural modes are the natural-frequency estimate's, its loop what the
controller runs; its predictions checked against the nonlinear rig."""

import dataclasses
import math

import numpy as np
import pytest

from cranehil.model.crane import load_crane
from cranehil.model.structure import estimate_hz
from cranehil.tools.coupled_model import Gains, operating_point, system_matrix

ONES = np.ones(2)


@pytest.fixture(scope="module")
def crane():
    return load_crane("hmf680")


def _op(crane, shoulder_deg, elbow_deg, extension_m, load_kg, raising=True):
    return operating_point(crane, crane.structure, math.radians(shoulder_deg), math.radians(elbow_deg),
                           extension_m, load_kg, raising)


def _degree(crane, op, kp=1.5, ki=0.3):
    a = system_matrix(op, crane.valve_dynamics, Gains(kp, ki, None), ONES, ONES, 1.0)
    return np.linalg.eigvals(a).real.max()


@pytest.mark.parametrize("pose", [(20, -65, 4.5, 200), (80, -20, 7.0, 400), (-10, -150, 2.0, 0)])
def test_blocked_valves_give_the_estimates_two_frequencies(crane, pose):
    """Valves shut, no friction, no gravity stiffness: what is left is Münzer §2.5's spring-mass system."""
    op = dataclasses.replace(_op(crane, *pose), operating_flow_m3s=np.zeros(2), friction_n_m_s_rad=np.zeros(2),
                             gravity_stiffness_n_m_rad=np.zeros((2, 2)))
    eig = np.linalg.eigvals(system_matrix(op, crane.valve_dynamics, Gains(0.0, 0.0, None), ONES, ONES, 1.0))
    structural = sorted({round(abs(w.imag) / (2 * math.pi), 6) for w in eig if abs(w.real) < 1e-6 and w.imag})
    f1, f2 = estimate_hz(crane, crane.structure, math.radians(pose[0]), math.radians(pose[1]), *pose[2:])
    assert structural == pytest.approx([f1, f2], rel=1e-6)


def test_a_stiffer_position_loop_destabilises_the_lowest_mode(crane):
    """Feeding back the cylinder-side angle of a bending beam removes damping in proportion to the gain."""
    op = _op(crane, 80, -20, 7.0, 400)
    degrees = [_degree(crane, op, kp, 0.2 * kp) for kp in (0.25, 0.5, 1.0, 1.5, 3.0)]
    assert degrees == sorted(degrees)
    assert degrees[-1] - degrees[0] > 0.3


def test_flow_error_scales_the_loop_gain_like_the_gain_itself(crane):
    """K_f/K̂_f = 1.25 at kp is the loop with 1.25·kp (the damping units off)."""
    op, valve = _op(crane, 50, -65, 4.5, 200), crane.valve_dynamics
    high = system_matrix(op, valve, Gains(1.5, 0.3, None), np.full(2, 1.25), ONES, 1.0)
    scaled = system_matrix(op, valve, Gains(1.875, 0.375, None), ONES, ONES, 1.0)
    assert np.allclose(np.sort_complex(np.linalg.eigvals(high)), np.sort_complex(np.linalg.eigvals(scaled)))


def test_orifice_valves_are_refused_by_name():
    usewood = load_crane("usewood")
    with pytest.raises(ValueError, match=r"usewood.*pressure-compensated"):
        operating_point(usewood, usewood.structure, 0.3, -1.0, 2.0, 0.0, True)
