"""The mechanics' kernels: the links' mass matrix and gravity, the payload (rigid or on a rope), the
extension, the slew and the spools (Münzer eq. 2.13-2.15; rad, m, N m).
"""

from __future__ import annotations

import math

from .compiled import kernel
from .cylinders import (
    STOP_DAMPING_S,
    chamber_rates,
    chamber_volumes,
    coulomb_force,
    end_stop,
    hold_if_locked,
    piston_force,
)
from .layout import (
    ALPHA,
    ALPHA_D,
    BETA,
    BETA_D,
    C1,
    C2,
    EXT,
    EXT_D,
    GEO_GEAR,
    GRAV,
    HYD_DEAD_VOLUME_A,
    HYD_DEAD_VOLUME_B,
    J_SLEW,
    K_STOP,
    L1,
    LIM_MAX,
    LIM_MIN,
    LOAD,
    M1,
    M2,
    M_EXT,
    M_PAYLOAD,
    PAY_VX,
    PAY_VY,
    PAY_X,
    PAY_Y,
    ROPE_C,
    ROPE_K,
    ROPE_L,
    SLEW,
    SLEW_D,
    SPOOL,
    SPOOL_D,
    VISC,
    WN,
    WORK_LENGTH,
    ZETA_V,
)

EXT_STOP_GAIN = 50.0  # the extension's end-stop stiffness (N/m) per unit K_STOP (N m/rad)


@kernel
def lever_arms(x, sc):
    """(l1, l2, cos α, sin α, cos(α+β), sin(α+β)): the links' lengths (m) and directions."""
    alpha_beta = x[ALPHA] + x[BETA]
    return sc[L1], x[EXT], math.cos(x[ALPHA]), math.sin(x[ALPHA]), math.cos(alpha_beta), math.sin(alpha_beta)


@kernel
def mass_matrix(sc, l2, beta):
    """(m_αα, m_αβ, m_ββ) (kg m²) of eq. 2.13-2.15 at extension `l2` (m) and elbow angle `beta` (rad), the
    centres of mass at c1, c2 of the beams as natural_frequency has it, the load at the tip."""
    l1, m1, m2, ml, c1, c2 = sc[L1], sc[M1], sc[M2], sc[LOAD], sc[C1], sc[C2]
    cb = math.cos(beta)
    j1, j2 = l1 * l1 * (c1 * c1 + 1.0 / 12.0), l2 * l2 * (c2 * c2 + 1.0 / 12.0)
    m_aa = m1 * j1 + m2 * (l1 * l1 + j2 + 2.0 * c2 * l1 * l2 * cb) + ml * (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * cb)
    m_ab = m2 * (j2 + c2 * l1 * l2 * cb) + ml * (l2 * l2 + l1 * l2 * cb)
    return m_aa, m_ab, m2 * j2 + ml * l2 * l2


@kernel
def _gravity_torques(sc, arm):
    """Gravity's torques (N m) about the shoulder and the elbow."""
    l1, l2, ca, _, cab, _ = arm
    g, m1, m2, ml, c1, c2 = sc[GRAV], sc[M1], sc[M2], sc[LOAD], sc[C1], sc[C2]
    g_a = g * (m1 * c1 * l1 * ca + m2 * (l1 * ca + c2 * l2 * cab) + ml * (l1 * ca + l2 * cab))
    return g_a, g * (m2 * c2 * l2 * cab + ml * l2 * cab)


@kernel
def rope_forces(x, sc, arm, dx):
    """A payload on an elastic, slack-able rope from the tool centre: its rates into `dx`; returns the rope's
    pull (N, x and y) on the tool centre, towards the payload (0 without a hanging payload)."""
    l1, l2, ca, sa, cab, sab = arm
    f_x = f_y = 0.0
    if sc[M_PAYLOAD] > 0.0:
        dxr, dyr = x[PAY_X] - (l1 * ca + l2 * cab), x[PAY_Y] - (l1 * sa + l2 * sab)
        dist = math.sqrt(dxr * dxr + dyr * dyr)
        if dist > sc[ROPE_L]:
            vx = -(l1 * sa + l2 * sab) * x[ALPHA_D] - l2 * sab * x[BETA_D] + cab * x[EXT_D]
            vy = (l1 * ca + l2 * cab) * x[ALPHA_D] + l2 * cab * x[BETA_D] + sab * x[EXT_D]
            stretch_rate = ((x[PAY_VX] - vx) * dxr + (x[PAY_VY] - vy) * dyr) / dist
            tension = max(sc[ROPE_K] * (dist - sc[ROPE_L]) + sc[ROPE_C] * stretch_rate, 0.0)
            f_x, f_y = tension * dxr / dist, tension * dyr / dist
        dx[PAY_X], dx[PAY_Y] = x[PAY_VX], x[PAY_VY]
        dx[PAY_VX] = -f_x / sc[M_PAYLOAD]
        dx[PAY_VY] = -f_y / sc[M_PAYLOAD] - sc[GRAV]
    return f_x, f_y


@kernel
def link_rates(x, sc, arm, mass, tau_a, tau_b, f_x, f_y, dx):
    """The shoulder and elbow links' rates into `dx` from the cylinders' torques `tau_a`, `tau_b` (N m), gravity
    and the rope's pull (N) through the tool centre's Jacobian, over the mass matrix `mass`."""
    l1, l2, ca, sa, cab, sab = arm
    m_aa, m_ab, m_bb = mass
    g_a, g_b = _gravity_torques(sc, arm)
    ra = tau_a - g_a + f_x * -(l1 * sa + l2 * sab) + f_y * (l1 * ca + l2 * cab)
    rb = tau_b - g_b - f_x * l2 * sab + f_y * l2 * cab
    det = m_aa * m_bb - m_ab * m_ab
    dx[ALPHA] = x[ALPHA_D]
    dx[BETA] = x[BETA_D]
    dx[ALPHA_D] = (m_bb * ra - m_ab * rb) / det
    dx[BETA_D] = (m_aa * rb - m_ab * ra) / det


@kernel
def extension_rates(x, sc, hyd, lim, work, arm, f_x, f_y, dx):
    """The extension (j = 3): a rigid prismatic joint carrying its moving sections and the load, pulled by the
    rope (`f_x`, `f_y`, N); its end stop damped at half critical, which keeps the explicit step stable."""
    j = 3
    _, l2, _, _, cab, sab = arm
    v = x[EXT_D]
    m3 = sc[M_EXT] + sc[LOAD]
    f = piston_force(x, hyd, j) - sc[VISC] * v - coulomb_force(hyd, j, v) - m3 * sc[GRAV] * sab + f_x * cab + f_y * sab
    k_end = EXT_STOP_GAIN * sc[K_STOP]
    f = end_stop(f, l2, v, lim[j, LIM_MIN], lim[j, LIM_MAX], k_end, math.sqrt(k_end * m3))
    dx[EXT] = v
    dx[EXT_D] = f / m3
    work[WORK_LENGTH, j] = l2
    va, vb = chamber_volumes(hyd, j, l2, lim[j, LIM_MIN], lim[j, LIM_MAX])
    chamber_rates(x, sc, hyd, work, j, va, vb, v, dx)
    hold_if_locked(hyd, j, EXT, dx)


@kernel
def slew_rates(x, sc, geo, hyd, lim, work, arm, dx):
    """The slew (j = 0): a hydraulic motor with constant chamber volumes turning the arm, whose inertia about
    the slew axis follows the reach."""
    j = 0
    l1, l2, ca, _, cab, _ = arm
    m1, m2, c1, c2 = sc[M1], sc[M2], sc[C1], sc[C2]
    reach = l1 * ca + l2 * cab
    inertia = sc[J_SLEW] + m1 * (l1 * ca) ** 2 * (c1 * c1 + 1.0 / 12.0) \
        + m2 * (l1 * ca + c2 * l2 * cab) ** 2 + sc[LOAD] * reach * reach
    gear, w = geo[j, GEO_GEAR], x[SLEW_D]
    xdot = gear * w
    tau = (piston_force(x, hyd, j) - sc[VISC] * xdot - coulomb_force(hyd, j, xdot)) * gear
    tau = end_stop(tau, x[SLEW], w, lim[j, LIM_MIN], lim[j, LIM_MAX], sc[K_STOP], STOP_DAMPING_S * sc[K_STOP])
    dx[SLEW] = w
    dx[SLEW_D] = tau / inertia
    chamber_rates(x, sc, hyd, work, j, hyd[j, HYD_DEAD_VOLUME_A], hyd[j, HYD_DEAD_VOLUME_B], xdot, dx)
    hold_if_locked(hyd, j, SLEW, dx)


@kernel
def spool_rates(x, sc, u, dx):
    """The spools: 2nd order towards the (already delayed) references `u`, rate limited in `advance`."""
    for j in range(4):
        dx[SPOOL + j] = x[SPOOL_D + j]
        dx[SPOOL_D + j] = sc[WN] * sc[WN] * (u[j] - x[SPOOL + j]) - 2.0 * sc[ZETA_V] * sc[WN] * x[SPOOL_D + j]
