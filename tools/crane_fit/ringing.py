"""The structure's ringing after a release: its natural frequency and damping at each rest's configuration,
and from them the joints' stiffness scale against the data sheet (carried by the oil's bulk modulus).

The strain gauge over the first `WINDOW_S` of a rest is fitted with a damped oscillation about a constant,
c + e^(−σt)(a·cos ωt + b·sin ωt) (scipy's curve_fit, started from the spectrum's lowest peak,
`identify.lowest_peak_hz`): f_n = √(ω² + σ²)/2π, ζ = σ/√(ω² + σ²). A rest whose ringing is under `MIN_SNR`
times the fit's residual is left out (the release was too gentle to ring). The stiffness scale k multiplies
the oil's bulk modulus in the data sheet's §2.5 estimate, with the fitted masses and payload, so that the
estimate meets the measured frequencies: the oil springs in series with the beams are most of each joint's
stiffness (a beam's stiffness moves the frequency a tenth as much), and no sensor on the bus sees a beam bend
apart from its cylinder, so the beams keep the data sheet's stiffness and the oil takes what the frequencies
show.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, curve_fit

from cranehil.dbc.vocabulary import JOINT_SENSORS
from cranehil.model.crane import CraneSpec
from cranehil.model.structure import StructureSpec, estimate_hz
from cranehil.tools.identify import lowest_peak_hz

from .bus_log import BusLog
from .estimate import Estimate
from .holds import Span, window_mean

WINDOW_S = 4.0
MIN_RELEASES = 3
OUTLIER = 0.3   # |ln| of a release's scale against the median
SCALE_RANGE = (0.2, 5.0)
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


def scaled_structure(s: StructureSpec, mass_scale: float, oil_scale: float) -> StructureSpec:
    """The data sheet's structure with its masses and its oil's bulk modulus scaled."""
    return dataclasses.replace(s, shoulder_mass_kg=s.shoulder_mass_kg * mass_scale,
                               extension_mass_kg=s.extension_mass_kg * mass_scale,
                               extension_moving_mass_kg=s.extension_moving_mass_kg * mass_scale,
                               bulk_modulus_pa=s.bulk_modulus_pa * oil_scale)


def fit_stiffness(crane: CraneSpec, events: list[Ringing], mass_scale: float, payload_kg: float) -> Estimate:
    """Per release the oil's scale that puts the §2.5 estimate on the measured frequency; their median, a
    release more than `OUTLIER` off it (another mode, or a disturbed rest) left out of the spread."""
    if len(events) < MIN_RELEASES:
        return Estimate.not_identified(1.0, "1", f"{len(events)} release(s) that rang, {MIN_RELEASES} needed")

    def misfit(scale: float, r: Ringing) -> float:
        s = scaled_structure(crane.structure, mass_scale, scale)
        return math.log(estimate_hz(crane, s, r.shoulder, r.elbow, r.extension_m, payload_kg)[0] / r.frequency_hz)

    scales = []
    for r in events:
        low, high = misfit(SCALE_RANGE[0], r), misfit(SCALE_RANGE[1], r)
        if low < 0 < high:
            scales.append(brentq(misfit, *SCALE_RANGE, args=(r,), xtol=1e-4))
    if len(scales) < MIN_RELEASES:
        return Estimate.not_identified(1.0, "1", f"{len(scales)} release(s) within the estimate's reach")
    ratios = np.array(scales)
    centre = float(np.median(ratios))
    kept = ratios[np.abs(np.log(ratios / centre)) < OUTLIER]
    sigma = 1.4826 * float(np.median(np.abs(kept - centre))) / math.sqrt(len(kept))
    return Estimate(centre, sigma, True, "1", f"{len(kept)} of {len(events)} releases")
