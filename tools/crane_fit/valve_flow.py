"""A valve's flow gain and dead-band per direction, from spool position against joint speed in steady holds.

Each hold of one valve alone (the others commanded shut, so the pump is not the limit) gives a point: the
valve's spool position (ValveStatus, its own measurement) and the flow its joint's speed needs, the slope of
the joint sensor over the hold times the cylinder's geometry term and the area of the direction
(`flow_fit.measured_flow`). The valve's firmware opens its spool straight to the dead-band it believes in, so
no hold sits inside the true dead-band: its edge is where the fitted curve, pinned by holds just past it,
reaches zero flow (as the thesis's calibration finds it, §3.3.1). A hold within `STOP_MARGIN` of an end stop
is left out. Per direction the data sheet's curve is fitted with two numbers: a flow scale k and a dead-band d,
Q(s) = k · Q_sheet((|s| − d)/(1 − d)) (Münzer §3.3.1's shape), by least squares; their standard deviations
come from the fit's covariance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from cranehil.dbc.vocabulary import JOINT_SENSORS
from cranehil.model.crane import JointSpec
from cranehil.model.flow_characteristic import DirectionCurve
from cranehil.tools.flow_fit import measured_flow

from .bus_log import BusLog
from .estimate import Estimate
from .holds import holds_alone, window_mean

STOP_MARGIN = 0.03      # of the joint's range
PUMP_SHARE = 0.97
CLOSED = 0.02          # a spool this near the centre did not open: the hold shows no flow characteristic
MIN_SAMPLES = 10        # joint sensor samples a hold needs (0.2 s at 50 Hz)
MIN_MOVING = 3          # moving holds a direction needs for its flow scale
MAX_DEADBAND_SIGMA = 0.02
EDGE_SPAN = 0.1         # a moving hold this close to the fitted dead-band's edge (spool fraction) pins it


@dataclass(frozen=True)
class FlowPoint:
    spool: float        # signed spool position (fraction of stroke, + extend)
    flow_m3s: float     # signed valve flow


@dataclass(frozen=True)
class FlowScaleFit:
    flow_scale: Estimate
    deadband: Estimate
    points: int
    residual_rms_m3s: float


def flow_points(log: BusLog, joint: JointSpec, others: list[int], pump_m3s: float = math.inf) -> list[FlowPoint]:
    """One point per steady hold of `joint`'s valve alone whose flow stayed under `PUMP_SHARE` of `pump_m3s`
    (what the pump delivers: a valve that could pass more shows the pump, not itself)."""
    sensor = JOINT_SENSORS[joint.name]
    tq, q = log.signal(sensor, sensor)
    ts, spool = log.signal(f"ValveStatus_{joint.valve_number}", "SpoolPosition")
    margin = STOP_MARGIN * (joint.maximum - joint.minimum)
    out = []
    for span in holds_alone(log, joint.valve_number, others):
        m = span.mask(tq)
        s = window_mean(ts, spool, span)
        if m.sum() < MIN_SAMPLES or not abs(s) > CLOSED or not (joint.minimum + margin < q[m].min()
                                                                  and q[m].max() < joint.maximum - margin):
            continue
        flow = measured_flow(joint, tq[m], q[m])
        if abs(flow) < PUMP_SHARE * pump_m3s:
            out.append(FlowPoint(s, flow))
    return out


def _model(params: np.ndarray, s: np.ndarray, shape: tuple[float, ...]) -> np.ndarray:
    k, d = params
    x = np.clip((s - d) / (1.0 - d), 0.0, 1.0)
    c0, c1, c2, c3 = shape
    return np.where(s > d, k * (c0 + x * (c1 + x * (c2 + x * c3))), 0.0)


def fit_flow_scale(points: list[FlowPoint], sheet: DirectionCurve, rated_m3s: float, sign: float) -> FlowScaleFit:
    """The flow scale and dead-band of one direction (sign +1 extend, −1 retract) against the data sheet."""
    mine = [p for p in points if p.spool * sign > 0]
    s = np.array([abs(p.spool) for p in mine])
    q = np.array([max(p.flow_m3s * sign, 0.0) for p in mine]) / rated_m3s
    moving = int(np.sum(q > 0.01))
    if moving < MIN_MOVING:
        why = f"{moving} steady hold(s) with flow in this direction, {MIN_MOVING} needed"
        return FlowScaleFit(Estimate.not_identified(1.0, "1", why),
                            Estimate.not_identified(sheet.deadband, "1", why), len(mine), float("nan"))
    shape = tuple(c / rated_m3s for c in sheet.coefficients)
    result = least_squares(lambda p: _model(p, s, shape) - q, x0=[1.0, sheet.deadband],
                           bounds=([0.2, 0.0], [5.0, 0.6]), x_scale=[0.1, 0.02])
    dof = max(len(s) - 2, 1)
    residual = float(np.sqrt(np.sum(result.fun ** 2) / dof))
    sigma_k, sigma_d = _sigmas(result.jac, residual)
    k, d = (float(v) for v in result.x)
    near_edge = bool(np.any((q > 0.0) & (s < d + EDGE_SPAN)))
    deadband = (Estimate(d, sigma_d, True, "1", f"{len(s)} holds, the curve to zero flow")
                if near_edge and sigma_d < MAX_DEADBAND_SIGMA
                else Estimate.not_identified(sheet.deadband, "1", f"no steady hold within {EDGE_SPAN:g} of the "
                                             "dead-band's edge"))
    return FlowScaleFit(Estimate(k, sigma_k, True, "1", f"{moving} moving holds"), deadband, len(s),
                        residual * rated_m3s)


def _sigmas(jac: np.ndarray, residual: float) -> tuple[float, float]:
    try:
        cov = np.linalg.inv(jac.T @ jac) * residual ** 2
    except np.linalg.LinAlgError:
        return float("inf"), float("inf")
    return float(np.sqrt(max(cov[0, 0], 0.0))), float(np.sqrt(max(cov[1, 1], 0.0)))


def measured_curve(fit: FlowScaleFit, sheet: DirectionCurve) -> DirectionCurve:
    """The direction's curve as fitted: the sheet's shape scaled, from the fitted dead-band."""
    k = fit.flow_scale.value
    return DirectionCurve(fit.deadband.value, tuple(c * k for c in sheet.coefficients))
