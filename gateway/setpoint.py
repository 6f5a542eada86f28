"""Set-point generation: the operator's tool-centre velocity, rate-limited to an acceleration bound.

Bak & Hansen's rule for the ramp time, t_r ≥ 6/ω_n, sets the bound: reaching
the nominal speed v_nom takes t_r, so |a| ≤ v_nom / t_r. The limiter acts on the
velocity vector as a whole, so the direction of travel is kept while ramping.
"""

from __future__ import annotations

import math


class VelocityRamp:
    def __init__(self, max_accel_m_s2: float):
        self.max_accel_m_s2 = max_accel_m_s2
        self.vx = 0.0
        self.vy = 0.0

    def update(self, target_x: float, target_y: float, dt_s: float) -> tuple[float, float]:
        dx, dy = target_x - self.vx, target_y - self.vy
        dist = math.hypot(dx, dy)
        step = self.max_accel_m_s2 * dt_s
        if dist > step:
            dx, dy = dx * step / dist, dy * step / dist
        self.vx += dx
        self.vy += dy
        return self.vx, self.vy

    def reset(self) -> None:
        self.vx = self.vy = 0.0

    @property
    def stopped(self) -> bool:
        return self.vx == 0.0 and self.vy == 0.0


def ramp_accel_limit(nominal_speed_m_s: float, natural_frequency_hz: float) -> float:
    """Acceleration bound from t_r ≥ 6/ω_n for reaching `nominal_speed_m_s`."""
    ramp_time_s = 6.0 / (2.0 * math.pi * natural_frequency_hz)
    return nominal_speed_m_s / ramp_time_s
