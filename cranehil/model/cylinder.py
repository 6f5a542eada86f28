"""Cylinder-to-joint geometry by the cosine law (Münzer eq. 2.25-2.28, domain §2).

A cylinder between pivots at distances a and b from the joint has length
L² = a² + b² − 2ab·cos(e), with the inside angle e = sign·θ + offset. Its
speed is L̇ = K_g·θ̇ with the geometry term K_g = ab·sin(e)/L (m/rad); the
joint torque is F·K_g. Rotary drives (slew) have a constant K_g, their
displacement per radian divided by a unit area. Telescopic joints map 1:1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class CylinderGeometry:
    kind: str  # "pivot" (cosine law), "rotary" (constant gear) or "linear" (joint is the stroke)
    pivot_a_m: float = 0.0
    pivot_b_m: float = 0.0
    offset_rad: float = 0.0
    sign: float = 1.0
    gear_m_per_rad: float = 1.0

    def inside_angle(self, joint: float) -> float:
        return self.sign * joint + self.offset_rad

    def length(self, joint: float) -> float:
        """Cylinder length (m) at joint coordinate `joint` (rad, or m for linear)."""
        if self.kind == "pivot":
            a, b = self.pivot_a_m, self.pivot_b_m
            return math.sqrt(a * a + b * b - 2 * a * b * math.cos(self.inside_angle(joint)))
        if self.kind == "rotary":
            return self.gear_m_per_rad * joint
        return joint

    def gain(self, joint: float) -> float:
        """K_g = dL_cyl/d(joint): m/rad for pivots and rotary drives, 1 for linear joints."""
        if self.kind == "pivot":
            e = self.inside_angle(joint)
            return self.sign * self.pivot_a_m * self.pivot_b_m * math.sin(e) / self.length(joint)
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
