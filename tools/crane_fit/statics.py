"""What the crane holds at rest: the payload and the beams' masses from the cylinder pressures, and the strain
gauge's factor from the elbow's torque.

In every rest (all valves shut, after the release's ringing) the shoulder and elbow cylinders hold gravity:
their torque F·K_g, F = p_piston·A_piston − p_rod·A_rod from the pressures at the cylinder, equals Münzer's
static torques (eq. 2.13-2.15's potential): τ = m·G_beams(α, β, l) + (tool + payload)·g·lever(α, β, l),
linear in the beams' mass scale m and the payload. Both joints over all rests are one least-squares problem;
the standard deviations come from its residuals. The strain gauge reads the torque the extension beam carries
at the elbow, which at rest is the elbow cylinder's: the factor is their least-squares ratio.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cranehil.dbc.vocabulary import JOINT_PRESSURES, JOINT_SENSORS
from cranehil.model.crane import CraneSpec
from cranehil.model.natural_frequency import gravity_torques
from cranehil.model.units import G

from .bus_log import BusLog
from .estimate import Estimate
from .holds import RING_S, Span, window_mean

MIN_RESTS = 3


@dataclass(frozen=True)
class Pose:
    """One rest's means: joint sensors (rad, m), the shoulder's and elbow's cylinder torques (N m), strain."""

    shoulder: float
    elbow: float
    extension_m: float
    torque_shoulder_n_m: float
    torque_elbow_n_m: float
    strain_um_m: float


@dataclass(frozen=True)
class Statics:
    payload_kg: Estimate
    mass_scale: Estimate
    strain_factor: Estimate    # measured strain per the data sheet's strain per torque
    poses: int


def poses(log: BusLog, crane: CraneSpec, rests: list[Span]) -> list[Pose]:
    out = []
    for rest in rests:
        span = Span(rest.start_s + RING_S, rest.end_s)
        q = {j: window_mean(*log.signal(JOINT_SENSORS[j], JOINT_SENSORS[j]), span) for j in JOINT_SENSORS}
        torques = [_cylinder_torque(log, crane, j, q[j], span) for j in ("shoulder", "elbow")]
        strain = window_mean(*log.signal("BeamStrain", "BeamStrain"), span)
        values = [q["shoulder"], q["elbow"], q["extension"], *torques]
        if all(np.isfinite(values)):   # the strain may be missing: the payload and masses do not need it
            out.append(Pose(*values, strain))
    return out


def _cylinder_torque(log: BusLog, crane: CraneSpec, joint: str, angle: float, span: Span) -> float:
    spec, message = crane.joint(joint), JOINT_PRESSURES[joint]
    piston = window_mean(*log.signal(message, "PistonPressure"), span)
    rod = window_mean(*log.signal(message, "RodPressure"), span)
    force = piston * spec.areas.piston_m2 - rod * spec.areas.annulus_m2
    return force * spec.geometry.gain(angle)


def fit_statics(crane: CraneSpec, found: list[Pose]) -> Statics:
    s = crane.structure
    if len(found) < MIN_RESTS:
        why = f"{len(found)} rest(s) with every sensor, {MIN_RESTS} needed"
        return Statics(Estimate.not_identified(0.0, "kg", why), Estimate.not_identified(1.0, "1", why),
                       Estimate.not_identified(1.0, "1", why), len(found))
    rows, rhs = [], []
    for p in found:
        beams = gravity_torques(crane.l1_m, p.extension_m, p.shoulder, p.elbow, s.shoulder_mass_kg,
                                s.extension_mass_kg, 0.0, G, s.shoulder_com_fraction, s.extension_com_fraction)
        lever = gravity_torques(crane.l1_m, p.extension_m, p.shoulder, p.elbow, 0.0, 0.0, 1.0, G)
        for k, torque in enumerate((p.torque_shoulder_n_m, p.torque_elbow_n_m)):
            rows.append((beams[k], lever[k]))
            rhs.append(torque - s.tool_mass_kg * lever[k])
    a, b = np.array(rows), np.array(rhs)
    (mass_scale, payload), sigma_m, sigma_p = _least_squares(a, b)
    mass_scale, payload = float(mass_scale), float(payload)
    if not mass_scale > 0:
        why = f"the rests give a mass scale of {mass_scale:.3g}: not physical"
        return Statics(Estimate.not_identified(0.0, "kg", why), Estimate.not_identified(1.0, "1", why),
                       _strain_factor(crane, found), len(found))
    note = f"{len(found)} rests"
    return Statics(Estimate(payload, sigma_p, True, "kg", note), Estimate(mass_scale, sigma_m, True, "1", note),
                   _strain_factor(crane, found), len(found))


def _strain_factor(crane: CraneSpec, found: list[Pose]) -> Estimate:
    with_strain = [p for p in found if np.isfinite(p.strain_um_m)]
    if len(with_strain) < MIN_RESTS:
        return Estimate.not_identified(1.0, "1", f"{len(with_strain)} rest(s) with the strain gauge, {MIN_RESTS} "
                                                 "needed")
    torque = np.array([p.torque_elbow_n_m for p in with_strain]) * crane.structure.strain_per_torque_um_m_per_n_m
    (factor,), sigma = _least_squares(torque[:, None], np.array([p.strain_um_m for p in with_strain]))
    if not factor > 0:
        return Estimate.not_identified(1.0, "1", f"the gauge read {float(factor):.3g} times the torque's strain "
                                                 "(reversed or dead)")
    return Estimate(float(factor), sigma, True, "1", f"{len(with_strain)} rests")


def _least_squares(a: np.ndarray, b: np.ndarray) -> tuple:
    """(solution, σ of each component...) of a·x ≈ b."""
    x, *_ = np.linalg.lstsq(a, b, rcond=None)
    dof = max(len(b) - a.shape[1], 1)
    residual = float(np.sum((a @ x - b) ** 2) / dof)
    cov = np.linalg.pinv(a.T @ a) * residual
    return (x, *(float(v) for v in np.sqrt(np.maximum(np.diag(cov), 0.0))))
