"""The artificial damping unit: the filtered force signal fed back into the spool reference.

u = −K · τs/(τs + 1) · p per direction of motion (Münzer §3.3.3, domain §6):
with the filter break below the system frequency it is pressure feedback,
above it pressure-derivative feedback. Discretised with the bilinear
(Tustin) transform at the valve's sample time, which keeps the high-pass
response's phase right up to a few Hz at 100 Hz sampling. A gain of zero (the
factory default) switches the unit off.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class DampingGains:
    gain: float = 0.0   # spool fraction per unit of the force signal (1/Pa or 1/(µm/m))
    tau_s: float = 0.1


class DampingUnit:
    def __init__(self, sample_s: float, extend: DampingGains | None = None, retract: DampingGains | None = None):
        self.sample_s = sample_s
        self.extend = extend or DampingGains()
        self.retract = retract or DampingGains()
        self._x_prev: float | None = None
        self._hp = 0.0

    def high_pass(self, x: float, tau_s: float) -> float:
        """One step of τs/(τs+1) by Tustin: y_k = a·y_{k-1} + b·(x_k − x_{k-1})."""
        if self._x_prev is None:
            self._x_prev = x
        t = self.sample_s
        a = (2 * tau_s - t) / (2 * tau_s + t)
        b = 2 * tau_s / (2 * tau_s + t)
        self._hp = a * self._hp + b * (x - self._x_prev)
        self._x_prev = x
        return self._hp

    def output(self, force: float, direction: int) -> float:
        """Spool correction for this sample; `direction` is the sign of the spool reference."""
        gains = self.extend if direction >= 0 else self.retract
        hp = self.high_pass(force, max(gains.tau_s, 1e-4))
        return -gains.gain * hp

    def reset(self) -> None:
        self._x_prev = None
        self._hp = 0.0
