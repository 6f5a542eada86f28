"""Kharitonov's theorem for interval polynomials (Münzer §4.2, eq. 4.5-4.10).

An interval polynomial δ(s) = Σ δ_i s^i with δ_i ∈ [x_i, y_i] is Hurwitz stable
for every choice of its coefficients if and only if its four Kharitonov
polynomials K1..K4 are; their roots are the extremal roots of the family.
Coefficients are in ascending powers of s throughout. `stability_degree` is
the largest real part of a polynomial's roots (1/s: negative is stable, its
magnitude the margin); the roots are found on a frequency scale at which the
coefficients are balanced, which keeps a 16th-order polynomial whose roots
span 0.1 to 100 rad/s well conditioned.
"""

from __future__ import annotations

import numpy as np

# which bound each coefficient takes, by power modulo 4 (eq. 4.7-4.10; False = lower x_i, True = upper y_i)
PATTERNS = {
    "K1": (False, False, True, True),
    "K2": (False, True, True, False),
    "K3": (True, False, False, True),
    "K4": (True, True, False, False),
}


def kharitonov_polynomials(lower: np.ndarray, upper: np.ndarray) -> dict[str, np.ndarray]:
    """K1..K4 from coefficient bounds (ascending powers); the bounds must be ordered."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if lower.shape != upper.shape or lower.ndim != 1:
        raise ValueError("coefficient bounds must be two vectors of the same length")
    if np.any(lower > upper):
        raise ValueError("lower coefficient bound above the upper one")
    powers = np.arange(len(lower)) % 4
    return {name: np.where(np.array(pattern)[powers], upper, lower) for name, pattern in PATTERNS.items()}


def roots_of(coefficients: np.ndarray) -> np.ndarray:
    """Roots (1/s) of a polynomial in ascending powers, found on the scale that balances its coefficients."""
    c = np.trim_zeros(np.asarray(coefficients, float), "b")
    n = len(c) - 1
    if n < 1:
        raise ValueError("a polynomial of degree 0 has no roots")
    if c[0] == 0.0:
        return np.concatenate([[0.0], roots_of(c[1:])]) if n > 1 else np.zeros(1)
    scale = abs(c[0] / c[-1]) ** (1.0 / n)  # geometric mean of the roots' magnitudes
    return np.roots((c * scale ** np.arange(n + 1))[::-1]) * scale


def stability_degree(coefficients: np.ndarray) -> float:
    """Largest real part of the roots (1/s) of a polynomial in ascending powers; negative is stable."""
    return float(np.max(roots_of(coefficients).real))


def coefficients_from_roots(roots: np.ndarray) -> np.ndarray:
    """Monic polynomials (ascending powers, real parts) of a batch of root sets, shape (batch, n) → (batch, n+1)."""
    roots = np.atleast_2d(roots)
    c = np.zeros((roots.shape[0], roots.shape[1] + 1), complex)
    c[:, 0] = 1.0  # built in descending powers, reversed at the end
    for k in range(roots.shape[1]):
        c[:, 1:k + 2] = c[:, 1:k + 2] - roots[:, k:k + 1] * c[:, 0:k + 1]
    return c.real[:, ::-1]
