"""Sensor models: true value in, measured value out, with a gain, an offset, seeded noise and a resolution.

All noise comes from one `numpy.random.Generator` owned by the plant and seeded
from the scenario, so a run is reproducible bit for bit; `Noise` draws its
standard normals a block at a time (a draw per call costs microseconds, and
the plant takes some fifteen a tick), the same numbers in the same order as
drawing them one by one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BLOCK = 1024


class Noise:
    """The standard normals of one generator, in order."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self._block: list[float] = []
        self._next = 0

    def standard_normal(self) -> float:
        if self._next == len(self._block):
            self._block, self._next = self.rng.standard_normal(BLOCK).tolist(), 0
        self._next += 1
        return self._block[self._next - 1]


@dataclass(frozen=True)
class SensorModel:
    noise_std: float = 0.0
    offset: float = 0.0
    resolution: float = 0.0
    gain: float = 1.0

    def measure(self, true_value: float, noise: Noise) -> float:
        """gain · true value + offset, plus noise, rounded to the resolution."""
        value = true_value * self.gain + self.offset
        if self.noise_std:
            value += self.noise_std * noise.standard_normal()
        if self.resolution:
            value = round(value / self.resolution) * self.resolution
        return value
