"""The valve's flow characteristic as its ten constants (Münzer §3.3.1, domain §3, §6).

Per direction: a dead-band d (spool fraction) and four cubic coefficients,
Q = c0 + c1·x + c2·x² + c3·x³ with x = (|s| − d)/(1 − d) the spool travel beyond
the dead-band, Q in m³/s; zero flow inside the dead-band. `inverse` gives the
spool position for a flow (the map is monotone over the stroke), through a
dense table so that the firmware's per-cycle cost stays constant.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

_TABLE_POINTS = 513


@dataclass(frozen=True)
class DirectionCurve:
    deadband: float
    coefficients: tuple[float, float, float, float]
    _x: np.ndarray = field(init=False, repr=False, compare=False)
    _q: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not 0.0 <= self.deadband < 1.0:
            raise ValueError(f"dead-band {self.deadband} must be in [0, 1)")
        x = np.linspace(0.0, 1.0, _TABLE_POINTS)
        q = np.polyval(self.coefficients[::-1], x)
        if np.any(np.diff(q) <= 0):
            raise ValueError(f"flow curve {self.coefficients} is not increasing over the stroke")
        object.__setattr__(self, "_x", x)
        object.__setattr__(self, "_q", q)

    def flow(self, magnitude: float) -> float:
        """Flow (m³/s) for a spool magnitude |s| in [0, 1]."""
        if magnitude <= self.deadband:
            return 0.0
        x = min((magnitude - self.deadband) / (1.0 - self.deadband), 1.0)
        c0, c1, c2, c3 = self.coefficients
        return max(c0 + x * (c1 + x * (c2 + x * c3)), 0.0)

    def spool(self, flow_m3s: float) -> float:
        """Spool magnitude beyond the dead-band edge that gives `flow_m3s` (saturates at full stroke)."""
        x = float(np.interp(flow_m3s, self._q, self._x))
        return self.deadband + x * (1.0 - self.deadband)


@dataclass(frozen=True)
class FlowCharacteristic:
    extend: DirectionCurve
    retract: DirectionCurve

    def flow(self, spool: float) -> float:
        """Signed flow (m³/s, + extend) for a signed spool position (fraction of stroke)."""
        return self.extend.flow(spool) if spool >= 0 else -self.retract.flow(-spool)

    def slope(self, flow_m3s: float) -> float:
        """dQ/du (m³/s per unit of spool stroke) where the valve gives the signed flow `flow_m3s`."""
        u, h = self.spool(flow_m3s), 1e-3
        return (self.flow(u + h) - self.flow(u - h)) / (2 * h)

    def spool(self, flow_m3s: float) -> float:
        """Signed spool position for a signed flow; 0 for zero flow."""
        if flow_m3s > 0:
            return self.extend.spool(flow_m3s)
        if flow_m3s < 0:
            return -self.retract.spool(-flow_m3s)
        return 0.0

    def constants(self) -> list[float]:
        """The ten constants in register order: dead-bands, then extend and retract coefficients."""
        return [self.extend.deadband, self.retract.deadband, *self.extend.coefficients, *self.retract.coefficients]

    @classmethod
    def from_constants(cls, values: list[float]) -> FlowCharacteristic:
        if len(values) != 10:
            raise ValueError(f"a flow characteristic has 10 constants, got {len(values)}")
        return cls(DirectionCurve(values[0], tuple(values[2:6])), DirectionCurve(values[1], tuple(values[6:10])))
