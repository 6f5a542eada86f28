"""Discrete parallel PI on a cylinder's position, as Villa Escusol tunes it (eq. 3.86, table 3.4): the test of his
simulated step drives the Usewood plant with it.

C(z) = K_p + K_i·T_s/(z − 1): the integral is forward Euler, so the sample's
own error enters the integral only from the next sample on. Input: the
position error (m); output: the valve's normalised input u (1 = rated current),
clipped to ±1 with the integral held while clipped (anti-windup).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PositionPI:
    kp_per_m: float
    ki_per_m_s: float
    ts_s: float
    integral: float = 0.0

    def update(self, error_m: float) -> float:
        u = self.kp_per_m * error_m + self.integral
        clipped = min(max(u, -1.0), 1.0)
        if clipped == u:
            self.integral += self.ki_per_m_s * self.ts_s * error_m
        return clipped
