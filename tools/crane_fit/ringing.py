"""The structure's ringing after a release: its natural frequency and damping at each rest's configuration,
and from them the stiffness scales of the beams and of the oil against the data sheet.

The strain gauge over the first `WINDOW_S` of a rest is fitted with a damped oscillation about a constant,
c + e^(−σt)(a·cos ωt + b·sin ωt) (scipy's curve_fit, started from the spectrum's lowest peak,
`identify.lowest_peak_hz`): f_n = √(ω² + σ²)/2π, ζ = σ/√(ω² + σ²). A rest whose ringing is under `MIN_SNR`
times the fit's residual is left out (the release was too gentle to ring). The rig's own plant, with the
fitted masses and payload, is kicked at rest at each release's pose (`identify.impulse_test`), and two
scales are what make it ring at the measured frequencies (scipy's least_squares on their logarithms): the
beams' bending stiffness (both beams as one: the shoulder's share of the lowest mode, d ln f/d ln k of
0.06 at 3.5 m to 0.02 at 6 m, is too small to tell apart; a third scale for it came out ±12 % on the plan)
and the oil's bulk modulus. They separate because the beams' share of the mode grows with the extension's
length while the oil's shrinks (measured on the plan's releases: at 3.5 m the oil carries about 2.4 times
the beams' share, at 5.7 m about 1.1 times). A release ringing more than `OUTLIER` off the data sheet's
plant (another mode, a disturbed rest) is left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from distributed import Client
from scipy.optimize import OptimizeResult, curve_fit, least_squares

from cranehil.dbc.vocabulary import JOINT_SENSORS
from cranehil.model.crane import CraneSpec
from cranehil.rig.plant.as_built import STRUCTURE_KEYS, AsBuilt
from cranehil.tools.batch import batch, values
from cranehil.tools.identify import ImpulseTest, impulse_test, lowest_peak_hz

from .bus_log import BusLog
from .estimate import Estimate
from .holds import Span, window_mean

WINDOW_S = 4.0
MIN_RELEASES = 4   # two scales and their spread
LN_SCALE_RANGE = (math.log(0.3), math.log(3.0))
LN_STEP = 1e-3   # the forward differences' step in each scale's logarithm
# The least squares stops when a step is under LN_XTOL·(LN_XTOL + |ln scales|) (scipy's rule, relative) or
# lowers the cost by under COST_FTOL of it; on the plan it stops after 5 or 6 trials (3 kicks a release each).
LN_XTOL, COST_FTOL = 1e-4, 1e-6
MAX_TRIALS = 30
MAX_CONDITION = 1e3   # of the normal matrix JᵀJ; beyond it the two scales are one (the plan gives about 40)
MIN_SPAN_M = 1.0      # the releases' extension lengths apart, for the beams' and the oil's shares to differ
KICK_S = 5.0   # each impulse test's strain record
OUTLIER = 0.3  # |ln| of a release's frequency against the data sheet's plant there
SKIP_S = 0.1
MIN_SNR = 5.0
BAND_HZ = (0.3, 8.0)


@dataclass(frozen=True)
class Ringing:
    shoulder: float      # rad
    elbow: float         # rad
    extension_m: float
    frequency_hz: float  # undamped natural frequency
    damping_ratio: float


def _oscillation(t, c, a, b, sigma, omega):
    return c + np.exp(-sigma * t) * (a * np.cos(omega * t) + b * np.sin(omega * t))


def ringing(log: BusLog, rest: Span) -> Ringing | None:
    t, strain = log.signal("BeamStrain", "BeamStrain")
    window = Span(rest.start_s + SKIP_S, min(rest.start_s + WINDOW_S, rest.end_s))
    m = window.mask(t)
    if m.sum() < 20:
        return None
    tt, y = t[m] - t[m][0], strain[m]
    omega0 = 2 * math.pi * lowest_peak_hz(y, float(np.median(np.diff(tt))), BAND_HZ)
    amplitude = float(np.ptp(y)) / 2
    try:
        p, _ = curve_fit(_oscillation, tt, y, p0=[y.mean(), y[0] - y.mean(), 0.0, 0.3, omega0], maxfev=4000)
    except (RuntimeError, ValueError):
        return None
    _, a, b, sigma, omega = p
    residual = float(np.std(y - _oscillation(tt, *p)))
    wn = math.hypot(omega, sigma)
    hz = wn / (2 * math.pi)
    if (math.hypot(a, b) < MIN_SNR * max(residual, 1e-9) or sigma <= 0 or not BAND_HZ[0] <= hz <= BAND_HZ[1]
            or amplitude <= 0):
        return None
    q = {j: window_mean(*log.signal(JOINT_SENSORS[j], JOINT_SENSORS[j]), window) for j in JOINT_SENSORS}
    if not all(np.isfinite(list(q.values()))):
        return None
    return Ringing(q["shoulder"], q["elbow"], q["extension"], hz, float(sigma / wn))


@dataclass(frozen=True)
class Springs:
    beams: Estimate   # both beams' bending stiffness against the data sheet's
    oil: Estimate     # the oil's bulk modulus against the data sheet's


def structure_as_fitted(mass_scale: float, beam_scale: float, oil_scale: float) -> AsBuilt:
    """The data sheet with its masses, both beams' bending stiffness and the oil's bulk modulus scaled, as the
    plant takes a crane's deviations."""
    structure = dict.fromkeys(STRUCTURE_KEYS, 1.0)
    structure.update(mass_scale=mass_scale, extension_ei_scale=beam_scale, shoulder_stiffness_scale=beam_scale,
                     bulk_modulus_scale=oil_scale)
    return AsBuilt(structure=structure)


class KickedPlant:
    """The rig's plant with the fitted masses and payload, kicked at rest at each release's pose
    (`identify.impulse_test`) for a batch of trial stiffness scales, one Dask task per test."""

    def __init__(self, crane: CraneSpec, events: list[Ringing], mass_scale: float, payload_kg: float,
                 client: Client):
        self.crane, self.events, self.mass_scale = crane, events, mass_scale
        self.payload_kg, self.client = max(payload_kg, 0.0), client

    def frequencies_hz(self, scales: list[tuple[float, float]]) -> np.ndarray:
        """[trial, release]: the lowest frequency at each release's pose for each (beams, oil) trial."""
        tests = [ImpulseTest(self.crane, structure_as_fitted(self.mass_scale, beams, oil), math.degrees(r.shoulder),
                             math.degrees(r.elbow), r.extension_m, self.payload_kg, KICK_S)
                 for beams, oil in scales for r in self.events]
        rows = values(batch(impulse_test, tests, client=self.client),
                      lambda i: f"the kick at {tests[i].shoulder_deg:.0f}° shoulder, {tests[i].elbow_deg:.0f}° elbow, "
                                f"{tests[i].extension_m:.2f} m")
        return np.reshape([row.measured_hz for row in rows], (len(scales), len(self.events)))


def fit_springs(crane: CraneSpec, events: list[Ringing], mass_scale: float, payload_kg: float,
                client: Client) -> Springs:
    """The beams' and the oil's stiffness scales whose plant (`KickedPlant`, on `client`'s cluster) rings at the
    measured frequencies, least squares of their logarithms; their standard deviations from the fit's
    covariance (the releases' scatter: the shoulder's own stiffness, taken as the beams', is a bias beside
    it). Not identified: too few releases in the lowest mode, or at too few extension lengths, or
    frequencies that do not tell the beams from the oil (an ill-conditioned fit), or a fit that ran to a
    bound or did not converge."""
    if why := _too_few(events):
        return _not_identified(why)
    sheet = KickedPlant(crane, events, mass_scale, payload_kg, client).frequencies_hz([(1.0, 1.0)])[0]
    events = [r for r, hz in zip(events, sheet, strict=True) if abs(math.log(hz / r.frequency_hz)) < OUTLIER]
    if why := _too_few(events):
        return _not_identified(why)
    best = _least_squares(KickedPlant(crane, events, mass_scale, payload_kg, client), events)
    normal = best.jac.T @ best.jac
    if not np.linalg.cond(normal) <= MAX_CONDITION:   # NaN too
        return _not_identified("the releases' frequencies do not tell the beams from the oil")
    if best.active_mask.any():
        which = " and ".join(name for name, at in zip(("the beams", "the oil"), best.active_mask, strict=True) if at)
        return _not_identified(f"the least squares took {which} to a bound, 0.3 or 3 times the data sheet")
    if best.status <= 0:
        return _not_identified(f"the least squares did not converge in {MAX_TRIALS} trials")
    covariance = np.linalg.inv(normal) * float(best.fun @ best.fun) / (len(events) - 2)
    beams, oil = np.exp(best.x)
    sigma = np.sqrt(np.diag(covariance)) * np.exp(best.x)
    lengths_m = [r.extension_m for r in events]
    note = f"{len(events)} releases at {min(lengths_m):.1f}-{max(lengths_m):.1f} m, the plant kicked at each pose"
    return Springs(Estimate(float(beams), float(sigma[0]), True, "1", note),
                   Estimate(float(oil), float(sigma[1]), True, "1", note))


def _too_few(events: list[Ringing]) -> str | None:
    """Why `events` cannot give two scales (too few, or at too few extension lengths), or None."""
    if len(events) < MIN_RELEASES:
        return f"{len(events)} release(s) that rang in the structure's lowest mode, {MIN_RELEASES} needed"
    lengths_m = [r.extension_m for r in events]
    if max(lengths_m) - min(lengths_m) < MIN_SPAN_M:
        return (f"releases at extension lengths {min(lengths_m):.1f}-{max(lengths_m):.1f} m only: {MIN_SPAN_M:g} m "
                "apart are needed to tell the beams from the oil")
    return None


def _not_identified(why: str) -> Springs:
    return Springs(Estimate.not_identified(1.0, "1", why), Estimate.not_identified(1.0, "1", why))


def _least_squares(kicked: KickedPlant, events: list[Ringing]) -> OptimizeResult:
    """scipy's least_squares over (ln beams, ln oil) from the data sheet: each trial one batch of kicks at the
    trial and a step up in each scale (its residuals and their forward differences)."""
    measured = np.log([r.frequency_hz for r in events])
    trials: dict[tuple[float, ...], tuple[np.ndarray, np.ndarray]] = {}

    def residuals_and_jacobian(ln_scales: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = tuple(ln_scales)
        if key not in trials:
            points = [ln_scales, *(ln_scales + LN_STEP * np.eye(2))]
            ln_hz = np.log(kicked.frequencies_hz([tuple(np.exp(q)) for q in points]))
            trials[key] = (ln_hz[0] - measured, (ln_hz[1:] - ln_hz[0]).T / LN_STEP)
        return trials[key]

    low, high = LN_SCALE_RANGE
    return least_squares(lambda q: residuals_and_jacobian(q)[0], [0.0, 0.0],
                         jac=lambda q: residuals_and_jacobian(q)[1], bounds=([low, low], [high, high]),
                         xtol=LN_XTOL, ftol=COST_FTOL, max_nfev=MAX_TRIALS)
