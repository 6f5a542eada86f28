"""Natural frequencies of the crane at a configuration (Münzer §2.5, eq. 2.36-2.39).

Each cylinder is replaced by its hydraulic spring K_h = β(A_p²/V_p + A_r²/V_r),
turned into a joint stiffness by the geometry term (K_h·K_g²) and put in
series with the structural spring of its beam (shoulder: 3EI/L1 from the tube
section; extension: 3EI/L2). With the 2×2 mass matrix of the shoulder and
elbow coordinates (beams L1, L2 with their centres of mass at fractions c1, c2
of their length and the inertia of a rod about it, m·L²/12, as in Münzer eq.
2.13-2.15 (c = ½) and Villa Escusol eq. 3.35-3.36; the point load at the tip) the frequencies
are the square roots of the eigenvalues of M⁻¹K. `gravity_torques` gives the
static torques of the same rods and load. Plain functions of numbers, so that
the plant, the controller's gain scheduler and minimum-force strategy, and the
tools use the same model.
"""

from __future__ import annotations

import math

import numpy as np


def mass_matrix(l1_m: float, l2_m: float, beta: float, m1_kg: float, m2_kg: float, load_kg: float,
                c1: float = 0.5, c2: float = 0.5) -> np.ndarray:
    """Mass matrix of (α, β) from the kinetic energies of eq. 2.13-2.15 (kg m²)."""
    c = math.cos(beta)
    j1, j2 = l1_m**2 * (c1 * c1 + 1 / 12), l2_m**2 * (c2 * c2 + 1 / 12)  # beams about their joints, per kg
    m_aa = m1_kg * j1 + m2_kg * (l1_m**2 + j2 + 2 * c2 * l1_m * l2_m * c) \
        + load_kg * (l1_m**2 + l2_m**2 + 2 * l1_m * l2_m * c)
    m_ab = m2_kg * (j2 + c2 * l1_m * l2_m * c) + load_kg * (l2_m**2 + l1_m * l2_m * c)
    m_bb = m2_kg * j2 + load_kg * l2_m**2
    return np.array([[m_aa, m_ab], [m_ab, m_bb]])


def hydraulic_stiffness(bulk_pa: float, piston_m2: float, rod_side_m2: float, piston_volume_m3: float,
                        rod_volume_m3: float) -> float:
    """K_h of a cylinder with both chambers closed (N/m), eq. 2.36."""
    return bulk_pa * (piston_m2**2 / piston_volume_m3 + rod_side_m2**2 / rod_volume_m3)


def series(*stiffnesses: float) -> float:
    return 1.0 / sum(1.0 / k for k in stiffnesses)


def natural_frequencies_hz(mass: np.ndarray, k_shoulder: float, k_elbow: float) -> tuple[float, float]:
    """(lowest, second) natural frequency in Hz for joint stiffnesses in N m/rad: ω² are the eigenvalues of
    M⁻¹K, the roots of det(K − ω²M) = 0, a quadratic a·λ² − b·λ + c for the 2×2 M and diagonal K (both
    positive definite: two positive roots; the smaller taken as c/λ_big, without cancellation)."""
    m_aa, m_ab, m_bb = float(mass[0, 0]), float(mass[0, 1]), float(mass[1, 1])
    a = m_aa * m_bb - m_ab * m_ab
    b = k_shoulder * m_bb + k_elbow * m_aa
    c = k_shoulder * k_elbow
    big = (b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a)
    return math.sqrt(c / (a * big)) / (2 * math.pi), math.sqrt(big) / (2 * math.pi)


def gravity_torques(l1_m: float, l2_m: float, alpha: float, beta: float, m1_kg: float, m2_kg: float,
                    load_kg: float, g: float = 9.81, c1: float = 0.5, c2: float = 0.5) -> tuple[float, float]:
    """Static torques (N m) the shoulder and elbow cylinders hold: ∂PE/∂α, ∂PE/∂β of the beams and the load."""
    ca, cab = math.cos(alpha), math.cos(alpha + beta)
    g_a = g * (m1_kg * c1 * l1_m * ca + m2_kg * (l1_m * ca + c2 * l2_m * cab) + load_kg * (l1_m * ca + l2_m * cab))
    g_b = g * (m2_kg * c2 * l2_m + load_kg * l2_m) * cab
    return g_a, g_b
