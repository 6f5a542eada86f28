"""Cylinder-to-joint geometry by the cosine law (Münzer eq. 2.25-2.28, Villa Escusol eq. 3.40-3.45, domain §2).

A cylinder between pivots at distances a and b from the joint has length
L² = a² + b² − 2ab·cos(e), with the inside angle e = sign·θ + offset. Its
speed is L̇ = K_g·θ̇ with the geometry term K_g = dL/dθ (m/rad); the joint
torque is F·K_g. A cylinder that drives its joint through a quadrangle (a
four-bar linkage, as on the Usewood crane's outer boom) has the length of
Villa Escusol eq. 3.41-3.45 and K_g by a central difference. Rotary drives
(slew) have a constant K_g, their displacement per radian divided by a unit
area. Telescopic joints map 1:1. The length functions are plain math so that
the compiled plant uses the very same ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

QUADRANGLE_STEP_RAD = 1e-6   # central-difference step for K_g of a quadrangle drive


def pivot_length(e: float, a: float, b: float) -> float:
    """Cosine law: distance between pivots at `a` and `b` (m) from the joint, inside angle `e` (rad)."""
    return math.sqrt(a * a + b * b - 2.0 * a * b * math.cos(e))


def quadrangle_length(q: float, b3: float, b4: float, b5: float, b6: float, b7: float,
                      l3: float, l4: float, l5: float, l6: float, l7: float) -> float:
    """Villa Escusol eq. 3.41-3.45: cylinder length (m) at joint angle `q` (rad) through the quadrangle
    with links l3..l7 (m) and fixed angles β3..β7 (rad)."""
    g2 = 0.5 * math.pi + b3 - b4 - b5 - q
    d1 = math.sqrt(l3 * l3 - 2.0 * math.cos(g2) * l3 * l4 + l4 * l4)
    c1 = min(max((d1 * d1 + l3 * l3 - l4 * l4) / (2.0 * d1 * l3), -1.0), 1.0)
    c2 = min(max((d1 * d1 + l5 * l5 - l6 * l6) / (2.0 * d1 * l5), -1.0), 1.0)
    g34 = math.acos(c1) + math.acos(c2)
    g5 = 1.5 * math.pi - b6 - b7 - g34
    return math.sqrt(l5 * l5 - 2.0 * math.cos(g5) * l5 * l7 + l7 * l7)


@dataclass(frozen=True)
class CylinderGeometry:
    kind: str  # "pivot" (cosine law), "quadrangle" (four-bar), "rotary" (constant gear) or "linear" (the stroke)
    pivot_a_m: float = 0.0
    pivot_b_m: float = 0.0
    offset_rad: float = 0.0
    sign: float = 1.0
    gear_m_per_rad: float = 1.0
    quadrangle: tuple[float, ...] = ()  # β3..β7 (rad), then l3..l7 (m)

    def inside_angle(self, joint: float) -> float:
        return self.sign * joint + self.offset_rad

    def length(self, joint: float) -> float:
        """Cylinder length (m) at joint coordinate `joint` (rad, or m for linear)."""
        if self.kind == "pivot":
            return pivot_length(self.inside_angle(joint), self.pivot_a_m, self.pivot_b_m)
        if self.kind == "quadrangle":
            return quadrangle_length(joint, *self.quadrangle)
        if self.kind == "rotary":
            return self.gear_m_per_rad * joint
        return joint

    def gain(self, joint: float) -> float:
        """K_g = dL_cyl/d(joint): m/rad for pivots, quadrangles and rotary drives, 1 for linear joints."""
        if self.kind == "pivot":
            e = self.inside_angle(joint)
            return self.sign * self.pivot_a_m * self.pivot_b_m * math.sin(e) / self.length(joint)
        if self.kind == "quadrangle":
            h = QUADRANGLE_STEP_RAD
            return (self.length(joint + h) - self.length(joint - h)) / (2.0 * h)
        if self.kind == "rotary":
            return self.gear_m_per_rad
        return 1.0


@dataclass(frozen=True)
class CylinderAreas:
    """Piston and annulus areas (m²), and which of them take the valve's flow in each direction."""

    piston_m2: float
    annulus_m2: float
    regenerative: bool = False

    @classmethod
    def from_bore(cls, bore_m: float, rod_m: float, regenerative: bool = False) -> CylinderAreas:
        piston = math.pi * bore_m * bore_m / 4
        return cls(piston, piston - math.pi * rod_m * rod_m / 4, regenerative)

    @property
    def extend_m2(self) -> float:
        # A regenerative circuit feeds the rod-side oil back to the piston side when extending,
        # so the pump only fills the rod volume: more speed per flow extending.
        return self.piston_m2 - self.annulus_m2 if self.regenerative else self.piston_m2

    @property
    def retract_m2(self) -> float:
        return self.annulus_m2

    def area(self, speed_or_flow: float) -> float:
        return self.extend_m2 if speed_or_flow >= 0 else self.retract_m2
