"""The structure's ringing after a release: its natural frequency and damping at each rest's configuration,
and from them the structure's stiffness scale against the data sheet.

The strain gauge over the first `WINDOW_S` of a rest is fitted with a damped oscillation about a constant,
c + e^(−σt)(a·cos ωt + b·sin ωt) (scipy's curve_fit, started from the spectrum's lowest peak,
`identify.lowest_peak_hz`): f_n = √(ω² + σ²)/2π, ζ = σ/√(ω² + σ²). A rest whose ringing is under `MIN_SNR`
times the fit's residual is left out (the release was too gentle to ring). The stiffness scale k multiplies
every spring of the structure (both beams' bending stiffness and the oil's bulk modulus): the rig's own plant,
with the fitted masses and payload, is kicked at rest at each release's pose (`identify.impulse_test`) and k
is what makes it ring at the measured frequencies. The bus shows the joints' stiffness, beam and oil in
series, not how it divides between them. A release ringing more than `OUTLIER` off the data sheet's plant
(another mode, a disturbed rest) is left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import curve_fit, minimize_scalar

from cranehil.dbc.vocabulary import JOINT_SENSORS
from cranehil.model.crane import CraneSpec
from cranehil.rig.plant.as_built import STRUCTURE_KEYS, AsBuilt
from cranehil.tools.identify import ImpulseTest, impulse_test, lowest_peak_hz

from .bus_log import BusLog
from .estimate import Estimate
from .holds import Span, window_mean

WINDOW_S = 4.0
MIN_RELEASES = 3
SCALE_RANGE = (0.3, 3.0)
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


def structure_as_fitted(mass_scale: float, stiffness_scale: float) -> AsBuilt:
    """The data sheet with its masses and all its springs (both beams and the oil) scaled, as the plant takes a
    crane's deviations."""
    structure = dict.fromkeys(STRUCTURE_KEYS, 1.0)
    structure.update(mass_scale=mass_scale, extension_ei_scale=stiffness_scale,
                     shoulder_stiffness_scale=stiffness_scale, bulk_modulus_scale=stiffness_scale)
    return AsBuilt(structure=structure)


def fit_stiffness(crane: CraneSpec, events: list[Ringing], mass_scale: float, payload_kg: float) -> Estimate:
    """The stiffness scale whose plant (the rig's own, kicked at rest at each release's pose with the fitted
    masses and payload: `identify.impulse_test`) rings at the measured frequencies, least squares of their
    logarithms; its spread from the releases one by one."""
    def log_ratio(scale: float, r: Ringing) -> float:
        kicked = ImpulseTest(crane, structure_as_fitted(mass_scale, scale), math.degrees(r.shoulder),
                             math.degrees(r.elbow), r.extension_m, max(payload_kg, 0.0), KICK_S)
        return math.log(impulse_test(kicked).measured_hz / r.frequency_hz)

    def misfit(scale: float, each: list[Ringing]) -> float:
        return sum(log_ratio(scale, r) ** 2 for r in each)

    events = [r for r in events if abs(log_ratio(1.0, r)) < OUTLIER]
    if len(events) < MIN_RELEASES:
        return Estimate.not_identified(1.0, "1", f"{len(events)} release(s) that rang in the structure's lowest "
                                                 f"mode, {MIN_RELEASES} needed")
    best = minimize_scalar(misfit, bounds=SCALE_RANGE, args=(events,), method="bounded", options={"xatol": 1e-3})
    residuals = [math.sqrt(misfit(best.x, [r])) for r in events]
    # d ln f / d ln k is about a half: a release's frequency off by ε moves its own scale by about 2ε
    sigma = 2.0 * float(np.std(residuals)) / math.sqrt(len(events)) * best.x
    return Estimate(float(best.x), sigma, True, "1", f"{len(events)} releases, the plant kicked at each pose")
