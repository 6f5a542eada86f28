"""Analog sensor signals: the 0.5-4.5 V ratiometric convention between a sensor and a valve input.

A sensor maps its measuring range [lo, hi] linearly onto 0.5..4.5 V; voltages
outside 0.25..4.75 V mean a broken wire or a short. The plant writes the
voltage, the valve firmware converts it back with its own copy of the scale.
"""

from __future__ import annotations

from dataclasses import dataclass

V_LOW, V_HIGH = 0.5, 4.5
V_FAULT_LOW, V_FAULT_HIGH = 0.25, 4.75


@dataclass(frozen=True)
class AnalogScale:
    lo: float
    hi: float

    def to_volts(self, value: float) -> float:
        v = V_LOW + (V_HIGH - V_LOW) * (value - self.lo) / (self.hi - self.lo)
        return min(max(v, 0.0), 5.0)

    def from_volts(self, volts: float) -> float:
        return self.lo + (self.hi - self.lo) * (volts - V_LOW) / (V_HIGH - V_LOW)

    @staticmethod
    def plausible(volts: float) -> bool:
        return V_FAULT_LOW <= volts <= V_FAULT_HIGH


ANGLE = AnalogScale(-3.2, 3.2)            # rad
LENGTH = AnalogScale(0.0, 13.0)           # m
PRESSURE = AnalogScale(0.0, 40e6)         # Pa
STRAIN = AnalogScale(-3000.0, 3000.0)     # µm/m
