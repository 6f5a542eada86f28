"""Set-point generation: the operator's tool-centre velocity, rate-limited to an acceleration bound.

Bak & Hansen's rule for the ramp time, t_r ≥ 6/ω_n, sets the bound: reaching
the nominal speed v_nom takes t_r, so |a| ≤ v_nom / t_r (the controller takes
v_nom as the fastest speed asked for since the crane was last at rest, so
starting and stopping each take t_r, and caps |a| at 1 m/s² as the thesis's
tests). The limiter acts on the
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


MAX_ACCEL_M_S2 = 1.0   # the acceleration cap of the thesis's tests (m/s²), where the ramp rule allows more
MIN_RAMP_TIME_S = 0.1  # before the first frequency estimate, and for very stiff cranes


def ramp_time_s(natural_frequency_hz: float) -> float:
    """The shortest ramp from rest to speed, t_r = 6/ω_n (s); MIN_RAMP_TIME_S without an estimate."""
    if natural_frequency_hz <= 0.0:
        return MIN_RAMP_TIME_S
    return max(6.0 / (2.0 * math.pi * natural_frequency_hz), MIN_RAMP_TIME_S)
