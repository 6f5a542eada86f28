"""Set-point generation: the operator's tool-centre velocity through linear ramps that keep its displacement.

Bak & Hansen's rule for the ramp time, t_r ≥ 6/ω_n: reaching a speed from rest,
and stopping, each take t_r, so the velocity step excites the lowest mode
little. The ramp is a moving average: the reference position is the
operator's commanded position (the integral of the commanded velocity)
averaged over the last t_r, so a velocity step becomes a linear ramp over
t_r, a change of direction a straight blend between the two velocities, and
once the command has been still for t_r the reference stands exactly where
the command put it, whatever t_r did meanwhile. A rate limiter with the live
t_r does not: a motion that starts where the crane is stiff (short ramp) and
stops where it is soft (long ramp) runs v·Δt_r/2 further than commanded, and
out-and-back strokes creep outwards by that much each (1.4 cm a round trip on
the line scenario). A window that changes at a rate ṫ_r bends the velocity by
only ṫ_r·v/2; the window is fractional (the oldest sample weighted by what is
left of it), so it changes smoothly. The controller also caps the
acceleration at 1 m/s² as the thesis's tests by lengthening the window.
"""

from __future__ import annotations

import math

MAX_ACCEL_M_S2 = 1.0   # the acceleration cap of the thesis's tests (m/s²), where the ramp rule allows more
MIN_RAMP_TIME_S = 0.1  # before the first frequency estimate, and for very stiff cranes
MAX_RAMP_TIME_S = 10.0  # the longest window the ramp keeps history for (s): ω_n ≥ 0.1 rad/s


class VelocityRamp:
    """The ramped tool-centre velocity (m/s) for a commanded one, one call per control cycle of `dt_s`."""

    def __init__(self, dt_s: float):
        self.dt_s = dt_s
        self._size = math.ceil(MAX_RAMP_TIME_S / dt_s) + 2
        self._positions = [(0.0, 0.0)] * self._size   # commanded positions, a ring indexed by sample
        self._sums = [(0.0, 0.0)] * self._size        # their running sums
        self.reset()

    def reset(self) -> None:
        """At rest where the command is; the history is anchored there (positions relative to it, m). The rings
        keep their old entries: a motion reads only samples it wrote itself, or the anchor before them."""
        self.vx = self.vy = 0.0
        self._sample = 0
        self._command = self._reference = (0.0, 0.0)
        self._still = 0   # samples since the command was last non-zero

    @property
    def stopped(self) -> bool:
        """At rest: the command still for a whole window and the reference on it (a velocity that passes
        through zero in a reversal is not a stop)."""
        return self._sample == 0

    def update(self, target_x: float, target_y: float, ramp_s: float) -> tuple[float, float]:
        """One cycle towards the commanded velocity (m/s) with the ramp time `ramp_s` (s)."""
        idle = target_x == 0.0 and target_y == 0.0
        if idle and (self._sample == 0 or (self._still and self._reference == self._command)):
            self.reset()   # the window has passed and the last step was taken
            return 0.0, 0.0
        self._still = self._still + 1 if idle else 0
        self._record(target_x, target_y)
        window = min(max(ramp_s / self.dt_s, 1.0), self._size - 2.0)
        whole = int(window)
        # once the window holds nothing but the command's end point, the reference is on it (a window that shrank
        # on the way there takes the rest in this step)
        rx, ry = self._command if self._still > whole else self._average(window, whole)
        self.vx = (rx - self._reference[0]) / self.dt_s
        self.vy = (ry - self._reference[1]) / self.dt_s
        self._reference = (rx, ry)
        return self.vx, self.vy

    def _record(self, vx: float, vy: float) -> None:
        cx, cy = self._command[0] + vx * self.dt_s, self._command[1] + vy * self.dt_s
        self._command = (cx, cy)
        sx, sy = self._at(self._sums, self._sample)
        self._sample += 1
        self._positions[self._sample % self._size] = (cx, cy)
        self._sums[self._sample % self._size] = (sx + cx, sy + cy)

    def _at(self, ring: list[tuple[float, float]], sample: int) -> tuple[float, float]:
        return ring[sample % self._size] if sample > 0 else (0.0, 0.0)   # before the motion: the anchor

    def _average(self, window: float, whole: int) -> tuple[float, float]:
        """The commanded position averaged over the last `window` samples (the oldest one weighted fractionally)."""
        now_x, now_y = self._at(self._sums, self._sample)
        old_x, old_y = self._at(self._sums, self._sample - whole)
        edge_x, edge_y = self._at(self._positions, self._sample - whole)
        part = window - whole
        return (now_x - old_x + part * edge_x) / window, (now_y - old_y + part * edge_y) / window


def ramp_time_s(natural_frequency_hz: float) -> float:
    """The shortest ramp from rest to speed, t_r = 6/ω_n (s); MIN_RAMP_TIME_S without an estimate."""
    if natural_frequency_hz <= 0.0:
        return MIN_RAMP_TIME_S
    return max(6.0 / (2.0 * math.pi * natural_frequency_hz), MIN_RAMP_TIME_S)
