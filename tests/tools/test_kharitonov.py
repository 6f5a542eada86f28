"""Kharitonov's four polynomials against eq. 4.7-4.10 and against the Routh condition of a cubic."""

import numpy as np
import pytest

from cranehil.tools.kharitonov import (
    coefficients_from_roots,
    kharitonov_polynomials,
    roots_of,
    stability_degree,
)


def test_the_four_polynomials_take_the_bounds_of_eq_4_7_to_4_10():
    x, y = np.arange(7.0), np.arange(7.0) + 10.0
    k = kharitonov_polynomials(x, y)
    assert list(k["K1"]) == [x[0], x[1], y[2], y[3], x[4], x[5], y[6]]
    assert list(k["K2"]) == [x[0], y[1], y[2], x[3], x[4], y[5], y[6]]
    assert list(k["K3"]) == [y[0], x[1], x[2], y[3], y[4], x[5], x[6]]
    assert list(k["K4"]) == [y[0], y[1], x[2], x[3], y[4], y[5], x[6]]


def _cubic_box_is_stable(a0, a1, a2) -> bool:
    """s³ + a2 s² + a1 s + a0 is Hurwitz iff all are positive and a2·a1 > a0; check the worst corner."""
    return min(a2) * min(a1) > max(a0) and min(a0) > 0


@pytest.mark.parametrize("a0", [(0.5, 0.9), (0.5, 1.5), (0.2, 0.99), (1.2, 3.0)])
def test_kharitonov_agrees_with_routh_on_a_cubic_box(a0):
    a1, a2 = (1.0, 2.0), (1.0, 2.0)
    lo, hi = np.array([a0[0], a1[0], a2[0], 1.0]), np.array([a0[1], a1[1], a2[1], 1.0])
    robust = max(stability_degree(p) for p in kharitonov_polynomials(lo, hi).values()) < 0
    assert robust == _cubic_box_is_stable(a0, a1, a2)


def test_every_member_of_a_robust_box_is_stable():
    rng = np.random.default_rng(7)
    lo, hi = np.array([2.0, 5.0, 6.0, 3.0, 1.0]), np.array([3.0, 6.0, 8.0, 4.0, 1.0])
    assert max(stability_degree(p) for p in kharitonov_polynomials(lo, hi).values()) < 0
    for _ in range(200):
        assert stability_degree(rng.uniform(lo, hi)) < 0


def test_roots_and_coefficients_round_trip_over_five_decades():
    roots = np.array([-0.01, -0.2 + 3j, -0.2 - 3j, -40.0, -1000.0])
    coeffs = coefficients_from_roots(roots[None, :])[0]
    assert np.allclose(coeffs[::-1], np.poly(roots).real)
    assert stability_degree(coeffs) == pytest.approx(-0.01, rel=1e-6)
    assert sorted(roots_of(coeffs).real) == pytest.approx(sorted(roots.real), rel=1e-6)


def test_bad_bounds_are_refused():
    with pytest.raises(ValueError, match="lower coefficient bound above"):
        kharitonov_polynomials(np.array([1.0, 2.0]), np.array([1.0, 1.0]))
    with pytest.raises(ValueError, match="degree 0"):
        stability_degree(np.array([3.0]))
