"""Gain scheduling of the valves' damping units (Münzer §3.4.3, tables 3.2-3.4).

The gains were tuned at a few configurations and fitted with a 2nd-order curve
against the estimated lowest natural frequency; `DampingSchedule` holds those
fits (least squares through the table points: the thesis's for the shoulder,
this rig's for the elbow) and evaluates them inside the tabulated frequency
range (clamped outside it). The shoulder's K is read as flow per pressure,
m³/(s·Pa), so dividing by the section's rated flow gives the valve's gain in
spool fraction per Pa; the elbow's K (valve volts per strain-bridge volts)
becomes spool fraction per µm/m through the valve's ±2.5 V command span and
the strain channel's 4 V per 6000 µm/m. The natural
frequency that drives the schedule is low-pass filtered with a time constant
of at least five periods of the slowest mode, so the scheduler stays well
below the structure's dynamics. The shoulder's gain is also capped so that
its pressure-feedback loop (gain × the flow characteristic's slope / the
piston side's oil compliance V/β) stays below a tenth of the spool's
bandwidth even with the flow gain 25 % above its estimate: with the cylinder
nearly retracted the piston side holds little oil, and the table's gains
there make the loop ring at the spool's frequency (found by `cranehil
stability`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# (f Hz, tau s, K) from Münzer tables 3.2-3.4 (domain §6)
SHOULDER_RAISING = ((3.790, 0.05, 0.0833e-10), (2.501, 0.20, 0.2083e-10), (1.672, 0.30, 0.2917e-10),
                    (1.163, 0.40, 0.3333e-10))
SHOULDER_LOWERING = ((3.59, 0.05, 0.0417e-10), (2.40, 0.08, 0.1042e-10), (1.60, 0.10, 0.1250e-10),
                     (1.09, 0.12, 0.1458e-10))
# The elbow's K (valve volts per strain volts) tuned on this rig by Münzer's procedure (§3.4.3): elbow lever steps of
# 40 % up and down at 2.3, 4.5 and 6.7 m of extension with 200 kg (`shoulder-steps` with steps.joint="elbow"),
# the gain raised until the ringing after the release is least, and no further than `cranehil stability` (§4)
# finds every corner of its error box stable (6 at 2.26 Hz with 8 at 1.38 Hz left corners unstable retracted with
# 400 kg); τ is the thesis's fit at those frequencies. The thesis's own table (2.73 Hz: 0.05, 2.00: 0.1, 1.27: 0.3,
# 0.95: 0.5) came from a gauge that "was not very sensitive and was plagued by noise", too weak to use at all
# retracted: on this rig's gauge (4 V per 6000 µm/m, 2 µm/m of noise) its gains leave the over-centre valve that
# lowers 400 kg ringing at 1.7 Hz, 7 cm off the triangle. Residual RMS after the release (cm, up/down) against a
# scale on the thesis's fit:
#   2.26 Hz: x1 0.30/0.92, x30 0.30/0.65, x100 0.14/0.42, x160 0.09/0.30
#   1.38 Hz: x10 0.39/0.22, x20 0.17/0.08, x30 0.10/0.10, x45 0.10/0.29
#   0.99 Hz: x3 1.21/0.88, x10 0.25/0.19, x15 0.59/0.60, x30 2.01/1.98
ELBOW = ((2.26, 0.133, 3.0), (1.38, 0.316, 6.0), (0.99, 0.454, 4.6))
VALVE_COMMAND_SPAN_V = 2.5
PRESSURE_LOOP_SHARE = 0.08  # of the spool's bandwidth: 0.1 with a 25 % flow-gain error
STRAIN_V_PER_UM_M = 4.0 / 6000.0


@dataclass(frozen=True)
class Fit:
    f_lo: float
    f_hi: float
    tau: np.ndarray
    gain: np.ndarray

    @classmethod
    def of(cls, table) -> Fit:
        f, tau, k = (np.array(col) for col in zip(*table, strict=True))
        return cls(float(f.min()), float(f.max()), np.polyfit(f, tau, 2), np.polyfit(f, k, 2))

    def __call__(self, f_hz: float) -> tuple[float, float]:
        f = min(max(f_hz, self.f_lo), self.f_hi)
        return max(float(np.polyval(self.tau, f)), 0.005), max(float(np.polyval(self.gain, f)), 0.0)


class DampingSchedule:
    def __init__(self, shoulder_rated_flow_m3s: float):
        self.shoulder_raising = Fit.of(SHOULDER_RAISING)
        self.shoulder_lowering = Fit.of(SHOULDER_LOWERING)
        self.elbow = Fit.of(ELBOW)
        self.shoulder_rated_flow_m3s = shoulder_rated_flow_m3s

    def shoulder(self, f_hz: float, raising: bool, cap: float = math.inf) -> tuple[float, float]:
        """(gain in spool fraction per Pa, at most `cap`; tau s) for the shoulder valve."""
        tau, k = (self.shoulder_raising if raising else self.shoulder_lowering)(f_hz)
        return min(k / self.shoulder_rated_flow_m3s, cap), tau

    def elbow_gains(self, f_hz: float) -> tuple[float, float]:
        """(gain in spool fraction per µm/m, tau s) for the elbow valve, both directions."""
        tau, k = self.elbow(f_hz)
        return k * STRAIN_V_PER_UM_M / VALVE_COMMAND_SPAN_V, tau


def pressure_loop_cap(valve_bandwidth_rad_s: float, flow_slope_m3s: float, piston_compliance_m3_pa: float) -> float:
    """The largest pressure-feedback gain (spool fraction per Pa) whose loop K·f'/C (1/s) stays at
    PRESSURE_LOOP_SHARE of the spool's bandwidth (rad/s); f' in m³/s per unit stroke, C in m³/Pa."""
    return PRESSURE_LOOP_SHARE * valve_bandwidth_rad_s * piston_compliance_m3_pa / flow_slope_m3s


class FrequencyFilter:
    """First-order filter for the natural-frequency estimate, at least five slowest periods slow."""

    def __init__(self, periods: float = 5.0):
        self.periods = periods
        self.value: float | None = None

    def update(self, f_hz: float, dt_s: float) -> float:
        if self.value is None:
            self.value = f_hz
        else:
            tau = self.periods / max(min(self.value, f_hz), 0.1)
            self.value += (1.0 - math.exp(-dt_s / tau)) * (f_hz - self.value)
        return self.value
