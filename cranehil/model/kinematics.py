"""In-plane kinematics of the knuckle-boom crane (Münzer §1.2.1, domain §2).

Cylindrical coordinates: x is the radius, y the height. q = (alpha, beta, L2):
shoulder angle from the horizontal, elbow angle relative to the shoulder beam
(both rad), extension length from the elbow to the tool centre (m). L1 is the
shoulder beam length (m). For a crane without a telescope (Villa Escusol's
two-link Usewood crane) `inverse_two_link` solves both angles, elbow up.
"""

from __future__ import annotations

import math

import numpy as np


def forward(l1_m: float, alpha: float, beta: float, l2_m: float) -> tuple[float, float]:
    """Tool-centre position (x, y) in m."""
    ab = alpha + beta
    return l1_m * math.cos(alpha) + l2_m * math.cos(ab), l1_m * math.sin(alpha) + l2_m * math.sin(ab)


def jacobian(l1_m: float, alpha: float, beta: float, l2_m: float) -> np.ndarray:
    """2x3 Jacobian d(x, y)/d(alpha, beta, L2)."""
    ab = alpha + beta
    s, c = math.sin(ab), math.cos(ab)
    return np.array([
        [-l1_m * math.sin(alpha) - l2_m * s, -l2_m * s, c],
        [l1_m * math.cos(alpha) + l2_m * c, l2_m * c, s],
    ])


def inverse_fixed_shoulder(l1_m: float, alpha: float, x_m: float, y_m: float) -> tuple[float, float]:
    """Elbow angle and extension length that put the tool centre at (x, y) with the shoulder at alpha."""
    dx = x_m - l1_m * math.cos(alpha)
    dy = y_m - l1_m * math.sin(alpha)
    return math.atan2(dy, dx) - alpha, math.hypot(dx, dy)


def inverse_two_link(l1_m: float, l2_m: float, x_m: float, y_m: float) -> tuple[float, float]:
    """Shoulder and elbow angles (rad, elbow up: β < 0) that put the tip of beams L1, L2 at (x, y)
    (Villa Escusol eq. 3.1-3.5). Raises ValueError out of reach."""
    r2 = x_m * x_m + y_m * y_m
    r = math.sqrt(r2)
    if not abs(l1_m - l2_m) <= r <= l1_m + l2_m:
        raise ValueError(f"({x_m:.3f}, {y_m:.3f}) m is out of reach of beams {l1_m} m and {l2_m} m")
    beta = math.acos(min(1.0, (l1_m * l1_m + l2_m * l2_m - r2) / (2 * l1_m * l2_m))) - math.pi
    alpha = math.atan2(y_m, x_m) + math.acos(min(1.0, (r2 + l1_m * l1_m - l2_m * l2_m) / (2 * r * l1_m)))
    return alpha, beta
