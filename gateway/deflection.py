"""Deflection compensation (Münzer ch. 5): the extension beam's bend from the strain gauge, as a feed-forward.

θ_d = K_s(l)·ε with K_s(l) = 1/(k_ε·K(l)): the strain ε (µm/m) is k_ε times the
beam torque and the beam bends by torque/K(l), K(l) = 3EI/l. The sign follows
the deflection (negative when the beam sags). The estimate is low-pass
filtered with a time constant well above the structure's period (≥ 5× slower
than its lowest natural frequency), so it acts as a slowly varying
feed-forward and not as feedback on the oscillation. The controller then
controls the virtual elbow angle β + θ_d, which is where the beam points.
"""

from __future__ import annotations

import math


class DeflectionEstimator:
    def __init__(self, strain_per_torque_um_m_per_n_m: float, extension_ei_n_m2: float, filter_tau_s: float = 1.0):
        self.k_strain = strain_per_torque_um_m_per_n_m
        self.ei = extension_ei_n_m2
        self.filter_tau_s = filter_tau_s
        self.theta_d: float | None = None

    def raw(self, strain_um_m: float, extension_m: float) -> float:
        """Unfiltered deflection angle (rad) for one strain reading at extension length `extension_m`."""
        return -strain_um_m / (self.k_strain * 3.0 * self.ei / extension_m)

    def update(self, strain_um_m: float, extension_m: float, dt_s: float) -> float:
        value = self.raw(strain_um_m, extension_m)
        if self.theta_d is None:
            self.theta_d = value
        else:
            self.theta_d += (1.0 - math.exp(-dt_s / self.filter_tau_s)) * (value - self.theta_d)
        return self.theta_d
