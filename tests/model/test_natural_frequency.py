"""The §2.5 natural-frequency estimate: limits it must reproduce exactly."""

import math

import numpy as np
import pytest
import scipy.linalg

from cranehil.model.natural_frequency import hydraulic_stiffness, mass_matrix, natural_frequencies_hz, series


def test_point_load_on_a_massless_jib_is_a_pendulum_spring():
    # shoulder made rigid: the lowest mode is the elbow spring against the load's inertia M_L L2²
    m = mass_matrix(3.2, 5.0, -0.5, 0.0, 0.0, 400.0)
    f1, _ = natural_frequencies_hz(m + np.diag([1e-9, 0.0]), 1e15, 1e6)
    assert f1 == pytest.approx(math.sqrt(1e6 / (400 * 25)) / (2 * math.pi), rel=1e-6)


def test_mass_matrix_is_symmetric_positive_definite_and_grows_with_load():
    for beta in np.linspace(-2.6, -0.3, 6):
        m0 = mass_matrix(3.2, 4.0, beta, 300, 350, 0)
        m4 = mass_matrix(3.2, 4.0, beta, 300, 350, 400)
        assert np.allclose(m0, m0.T) and np.all(np.linalg.eigvalsh(m0) > 0)
        assert np.all(np.linalg.eigvalsh(m4 - m0) >= -1e-9)


def test_stiffness_helpers():
    assert series(2.0, 2.0) == pytest.approx(1.0)
    k = hydraulic_stiffness(1.4e9, 0.02, 0.01, 0.004, 0.002)
    assert k == pytest.approx(1.4e9 * (0.02**2 / 0.004 + 0.01**2 / 0.002))


def test_frequency_falls_with_load_and_rises_with_stiffness():
    base = natural_frequencies_hz(mass_matrix(3.2, 6.0, -0.6, 300, 350, 0), 5e6, 1e6)[0]
    loaded = natural_frequencies_hz(mass_matrix(3.2, 6.0, -0.6, 300, 350, 400), 5e6, 1e6)[0]
    stiffer = natural_frequencies_hz(mass_matrix(3.2, 6.0, -0.6, 300, 350, 400), 5e6, 4e6)[0]
    assert loaded < base and stiffer > loaded


def test_the_closed_form_gives_the_generalized_eigenvalues_scipy_gives():
    """ω² of K x = ω² M x, from scipy's symmetric-definite solver, over masses and stiffnesses a crane spans
    (a stiff shoulder against a soft elbow and back)."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        m = mass_matrix(*rng.uniform([2, 3, -2.5, 100, 100, 0], [5, 9, 0.5, 900, 900, 1500]))
        k = rng.uniform(1e4, 1e8, 2)
        want = np.sqrt(scipy.linalg.eigh(np.diag(k), m, eigvals_only=True)) / (2 * np.pi)
        assert natural_frequencies_hz(m, *k) == pytest.approx(tuple(want), rel=1e-9)
