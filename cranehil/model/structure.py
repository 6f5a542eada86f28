"""The crane's structure as the natural-frequency estimate needs it: masses, beam stiffnesses, oil springs.

Read from the crane file's `[mechanics]` and `[hydraulics]` tables when the crane is loaded (units at
the edge: GPa, bar, L), so the plant, the controller's gain scheduler and the
tools estimate with the same numbers. `estimate_hz` applies Münzer §2.5 at a
configuration given by the joint sensors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cranehil.config import Config, ConfigError

from .natural_frequency import gravity_torques, hydraulic_stiffness, mass_matrix, natural_frequencies_hz, series
from .units import BAR

if TYPE_CHECKING:
    from .crane import CraneSpec


@dataclass(frozen=True)
class StructureSpec:
    shoulder_mass_kg: float
    extension_mass_kg: float
    extension_moving_mass_kg: float
    extension_ei_n_m2: float
    shoulder_stiffness_n_m_per_rad: float   # beam from its tube section, in series with the base if given
    bulk_modulus_pa: float
    dead_volume_m3: float
    strain_per_torque_um_m_per_n_m: float   # strain gauge on the fixed extension segment
    shoulder_com_fraction: float = 0.5      # centre of mass along the beam, as a fraction of its length
    extension_com_fraction: float = 0.5
    tool_mass_kg: float = 0.0               # grapple, hook or harvester head at the tool centre, before any load
    viscous_n_per_m_s: float = 0.0          # cylinder friction, per cylinder speed

    def mass_matrix(self, l1_m: float, l2_m: float, beta: float, load_kg: float) -> np.ndarray:
        """Mass matrix of (α, β) with the tool and `load_kg` at the tip (kg m²)."""
        return mass_matrix(l1_m, l2_m, beta, self.shoulder_mass_kg, self.extension_mass_kg,
                           self.tool_mass_kg + load_kg, self.shoulder_com_fraction, self.extension_com_fraction)

    def gravity_torques(self, l1_m: float, l2_m: float, alpha: float, beta: float, load_kg: float,
                        g: float = 9.81) -> tuple[float, float]:
        """Static shoulder and elbow torques (N m) with the tool and `load_kg` at the tip."""
        return gravity_torques(l1_m, l2_m, alpha, beta, self.shoulder_mass_kg, self.extension_mass_kg,
                               self.tool_mass_kg + load_kg, g, self.shoulder_com_fraction,
                               self.extension_com_fraction)

    def extension_stiffness(self, l2_m: float) -> float:
        """K(l) = 3EI/l (Münzer eq. 2.11), N m/rad."""
        return 3.0 * self.extension_ei_n_m2 / l2_m


def structure_from(cfg: Config, l1_m: float) -> StructureSpec:
    """The structure from a crane file's tables; `l1_m` is the shoulder beam's length (m)."""
    mech, hyd = cfg.section("mechanics"), cfg.section("hydraulics")
    tube = mech.get("shoulder_tube_m", list)
    if len(tube) != 3 or not all(isinstance(v, int | float) for v in tube):
        raise ConfigError(f"{cfg.source}: [mechanics] key 'shoulder_tube_m' must be [width, height, wall] in m")
    b, h, w = (float(v) for v in tube)
    if not 0 < 2 * w < min(b, h):
        raise ConfigError(f"{cfg.source}: [mechanics] shoulder_tube_m wall too thick for the section")
    inertia = (b * h**3 - (b - 2 * w) * (h - 2 * w) ** 3) / 12.0  # Münzer eq. 2.12
    k_beam = 3.0 * mech.number("youngs_modulus_gpa", minimum=1.0) * 1e9 * inertia / l1_m
    k_base = mech.number("base_stiffness_n_m_per_rad", 0.0, minimum=0.0)
    return StructureSpec(
        shoulder_mass_kg=mech.number("shoulder_mass_kg", minimum=0.0),
        extension_mass_kg=mech.number("extension_mass_kg", minimum=0.0),
        extension_moving_mass_kg=mech.number("extension_moving_mass_kg", minimum=1.0),
        extension_ei_n_m2=mech.number("extension_ei_n_m2", minimum=1e3),
        shoulder_stiffness_n_m_per_rad=k_beam if k_base == 0 else series(k_beam, k_base),
        bulk_modulus_pa=hyd.number("bulk_modulus_bar", minimum=100.0) * BAR,
        dead_volume_m3=hyd.number("dead_volume_l", minimum=0.01) * 1e-3,
        strain_per_torque_um_m_per_n_m=mech.number("strain_per_torque_um_m_per_kn_m", minimum=1e-6) * 1e-3,
        shoulder_com_fraction=mech.number("shoulder_com_fraction", 0.5, minimum=0.05, maximum=1.0),
        extension_com_fraction=mech.number("extension_com_fraction", 0.5, minimum=0.05, maximum=1.0),
        tool_mass_kg=mech.number("tool_mass_kg", 0.0, minimum=0.0),
        viscous_n_per_m_s=hyd.number("viscous_n_per_m_s", minimum=0.0),
    )


def chamber_volumes(crane: CraneSpec, s: StructureSpec, joint: str, angle: float) -> tuple[float, float]:
    """Oil volumes (m³) of the piston and rod chambers at joint position `angle`, dead volumes included."""
    spec = crane.joint(joint)
    g = spec.geometry
    lo, hi = sorted((g.length(spec.minimum), g.length(spec.maximum)))
    length = g.length(angle)
    return (s.dead_volume_m3 + spec.areas.piston_m2 * (length - lo),
            s.dead_volume_m3 + spec.areas.annulus_m2 * (hi - length))


def _joint_stiffness(crane: CraneSpec, s: StructureSpec, joint: str, angle: float) -> float:
    areas = crane.joint(joint).areas
    k_h = hydraulic_stiffness(s.bulk_modulus_pa, areas.piston_m2, areas.annulus_m2,
                              *chamber_volumes(crane, s, joint, angle))
    return k_h * crane.joint(joint).geometry.gain(angle) ** 2


def estimate_hz(crane: CraneSpec, s: StructureSpec, shoulder: float, elbow: float, extension_m: float,
                load_kg: float) -> tuple[float, float]:
    """(lowest, second) natural frequency (Hz) at joint angles `shoulder`, `elbow` (rad) and `extension_m`."""
    k_m = series(_joint_stiffness(crane, s, "shoulder", shoulder), s.shoulder_stiffness_n_m_per_rad)
    k_e = series(_joint_stiffness(crane, s, "elbow", elbow), s.extension_stiffness(extension_m))
    mass = s.mass_matrix(crane.l1_m, extension_m, elbow, load_kg)
    f1, f2 = natural_frequencies_hz(mass, k_m, k_e)
    if not math.isfinite(f1):
        raise ValueError("natural frequency estimate is not finite at this configuration")
    return f1, f2
