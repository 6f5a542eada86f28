"""Whether a path stays within the crane's reach: a pose within every joint's range for each point of it.

A point (x, y) of the tool centre is reachable when some shoulder angle in its
range puts the elbow angle and the extension length that reach the point
within theirs (every strategy moves the shoulder when the others reach their
limits); for a crane without a telescope, when the two-link solution (elbow
up) has both angles in range. Legs are
checked at every `STEP_M` along the straight line between their waypoints,
before a run, so a path the crane cannot follow is refused by its leg.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from cranehil.model.crane import CraneSpec
from cranehil.model.kinematics import inverse_two_link

STEP_M = 0.02
SHOULDER_SAMPLES = 721   # a quarter-degree grid over the shoulder's range


def reachable(crane: CraneSpec, x_m: float, y_m: float) -> bool:
    """Whether a pose within the joints' ranges puts the tool centre at (x, y) m."""
    shoulder, elbow, extension = (crane.joint(j) for j in ("shoulder", "elbow", "extension"))
    if extension.locked:
        try:
            alpha, beta = inverse_two_link(crane.l1_m, extension.minimum, x_m, y_m)
        except ValueError:
            return False
        return shoulder.minimum <= alpha <= shoulder.maximum and elbow.minimum <= beta <= elbow.maximum
    alpha = np.linspace(shoulder.minimum, shoulder.maximum, SHOULDER_SAMPLES)
    dx, dy = x_m - crane.l1_m * np.cos(alpha), y_m - crane.l1_m * np.sin(alpha)
    beta = np.angle(np.exp(1j * (np.arctan2(dy, dx) - alpha)))   # wrapped to (-π, π]
    length = np.hypot(dx, dy)
    ok = (beta >= elbow.minimum) & (beta <= elbow.maximum) & (length >= extension.minimum) & \
        (length <= extension.maximum)
    return bool(ok.any())


def first_unreachable(crane: CraneSpec, waypoints: list[tuple[float, float]]) -> tuple[int, float, float] | None:
    """(leg index, x, y) of the first point out of reach along the path through `waypoints`, or None."""
    for leg, ((x0, y0), (x1, y1)) in enumerate(itertools.pairwise(waypoints)):
        steps = max(1, math.ceil(math.hypot(x1 - x0, y1 - y0) / STEP_M))
        for k in range(steps + 1):
            x, y = x0 + (x1 - x0) * k / steps, y0 + (y1 - y0) * k / steps
            if not reachable(crane, x, y):
                return leg, x, y
    return None
