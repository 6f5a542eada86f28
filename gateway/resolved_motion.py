"""Resolved motion rate control: joint velocities from the tool-centre velocity (Münzer ch. 6).

Elbow-and-extension strategy (the thesis's default): the shoulder is locked and
the 2×2 part of the Jacobian for (β, L2) is inverted. Its determinant is −L2,
so it is singular only at zero extension; below `min_extension_m` the solution
is refused rather than blown up.
"""

from __future__ import annotations

import math

from cranehil.model.kinematics import jacobian


def elbow_extension_rates(l1_m: float, alpha: float, beta: float, l2_m: float, vx: float, vy: float,
                          min_extension_m: float = 0.5) -> tuple[float, float, float]:
    """(α̇, β̇, L̇2) that give the tool-centre velocity (vx, vy) with the shoulder locked."""
    if l2_m < min_extension_m:
        raise ValueError(f"extension {l2_m:.3f} m below {min_extension_m} m: elbow-extension Jacobian near singular")
    j = jacobian(l1_m, alpha, beta, l2_m)
    a, b, c, d = j[0, 1], j[0, 2], j[1, 1], j[1, 2]
    det = a * d - b * c
    if not math.isfinite(det) or abs(det) < 1e-9:
        raise ValueError("elbow-extension Jacobian singular")
    return 0.0, (d * vx - b * vy) / det, (-c * vx + a * vy) / det
