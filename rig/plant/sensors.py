"""Sensor models: true value in, measured value out, with a gain, an offset, seeded noise and a resolution.

All noise comes from one `numpy.random.Generator` owned by the plant and seeded
from the scenario, so a run is reproducible bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SensorModel:
    noise_std: float = 0.0
    offset: float = 0.0
    resolution: float = 0.0
    gain: float = 1.0

    def measure(self, true_value: float, rng: np.random.Generator) -> float:
        """gain · true value + offset, plus noise, rounded to the resolution."""
        value = true_value * self.gain + self.offset
        if self.noise_std:
            value += float(rng.normal(0.0, self.noise_std))
        if self.resolution:
            value = round(value / self.resolution) * self.resolution
        return value
