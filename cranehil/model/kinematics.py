"""In-plane kinematics of the knuckle-boom crane (Münzer §1.2.1, domain §2).

Cylindrical coordinates: x is the radius, y the height. q = (alpha, beta, L2):
shoulder angle from the horizontal, elbow angle relative to the shoulder beam
(both rad), extension length from the elbow to the tool centre (m). L1 is the
shoulder beam length (m).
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
