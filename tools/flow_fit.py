"""Fitting a valve's flow characteristic to measured (spool, flow) points (Münzer §3.3.1), per direction.

Model: no flow up to the dead-band d, then Q = c1·x + c2·x² + c3·x³ with
x = (|s| − d)/(1 − d) (c0 = 0: the dead-band is where the flow starts), fitted
by least squares over every point of the sweep, the zero-flow points inside
the dead-band included, so d comes out of the fit rather than a threshold.
The dead-band's hysteresis is reported as the difference between the edges
seen opening (rising spool) and closing (falling spool). The flow follows
from the joint's motion: the slope of the position samples over the steady
part of a hold, times the geometry term and the cylinder area of the direction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from cranehil.model.crane import JointSpec
from cranehil.model.flow_characteristic import DirectionCurve


@dataclass(frozen=True)
class DirectionFit:
    curve: DirectionCurve
    residual_rms_m3s: float
    points: int


def measured_flow(joint: JointSpec, times_s: np.ndarray, positions: np.ndarray) -> float:
    """Signed valve flow (m³/s) from joint position samples (rad or m) of a steady hold."""
    t = times_s - times_s.mean()
    rate = float(np.dot(t, positions - positions.mean()) / np.dot(t, t))
    speed = joint.geometry.gain(float(positions.mean())) * rate
    return speed * joint.areas.area(speed)


def _model(params: np.ndarray, s: np.ndarray) -> np.ndarray:
    d, c1, c2, c3 = params
    x = np.clip((s - d) / (1.0 - d), 0.0, None)
    return np.where(s > d, x * (c1 + x * (c2 + x * c3)), 0.0)


def fit_direction(spool: np.ndarray, flow_m3s: np.ndarray, rated_m3s: float) -> DirectionFit:
    """Dead-band and cubic for one direction from spool magnitudes and flow magnitudes."""
    s, q = np.abs(spool), np.abs(flow_m3s) / rated_m3s
    moving = s[q > 0.01]
    d0 = float(max(moving.min() - 0.02, 0.0)) if moving.size else 0.2
    result = least_squares(lambda p: _model(p, s) - q, x0=[d0, 0.5, 0.5, 0.0],
                           bounds=([0.0, 0.0, -5.0, -5.0], [0.6, 5.0, 5.0, 5.0]))
    d, c1, c2, c3 = (float(v) for v in result.x)
    residual = float(np.sqrt(np.mean(result.fun ** 2))) * rated_m3s
    return DirectionFit(DirectionCurve(d, (0.0, c1 * rated_m3s, c2 * rated_m3s, c3 * rated_m3s)), residual, len(s))


def deadband_hysteresis(spool: np.ndarray, flow_m3s: np.ndarray, rated_m3s: float) -> float:
    """Edge closing minus edge opening (spool fraction): the smallest moving spool on the falling
    half of the sweep, less that on the rising half."""
    s, moving = np.abs(spool), np.abs(flow_m3s) > 0.01 * rated_m3s
    half = len(s) // 2
    rising, falling = s[:half][moving[:half]], s[half:][moving[half:]]
    if not rising.size or not falling.size:
        return 0.0
    return float(falling.min() - rising.min())
