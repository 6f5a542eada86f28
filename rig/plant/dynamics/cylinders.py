"""The cylinders' kernels: piston forces, Coulomb friction, chamber volumes and pressure rates, burst hoses,
end stops, and the cylinder side of a boom joint through its beam's torsion spring (N, Pa/s).
"""

from __future__ import annotations

import math

from .compiled import kernel
from .elements import cylinder_length_gain, holding_valve_opening, orifice, series_gain
from .layout import (
    ALPHA,
    AUX_THETA_C_SHOULDER,
    AUX_TORQUE_SHOULDER,
    BETA,
    BULK,
    E_ACTUATORS,
    HYD_ANNULUS_AREA,
    HYD_BURST_A,
    HYD_BURST_B,
    HYD_COULOMB,
    HYD_DEAD_VOLUME_A,
    HYD_DEAD_VOLUME_B,
    HYD_LENGTH_MAX,
    HYD_LENGTH_MIN,
    HYD_LOCKED,
    HYD_OC_GAIN,
    HYD_OVERCENTRE,
    HYD_PISTON_AREA,
    HYD_REGENERATIVE,
    K_STOP,
    LIM_MAX,
    LIM_MIN,
    P_TANK,
    PRESSURE,
    SPOOL,
    VISC,
    WORK_K_OUT_A,
    WORK_K_OUT_B,
    WORK_LENGTH,
    WORK_QA,
    WORK_QB,
    ZETA_S,
)

COULOMB_SPEED_M_S = 0.005   # Coulomb friction is smoothed as tanh(v / this)
STOP_DAMPING_S = 0.2  # the angular end stops' damping per unit stiffness (s)


@kernel
def piston_force(x, hyd, j):
    """The chambers' net force on the piston (N, + extending)."""
    return hyd[j, HYD_PISTON_AREA] * x[PRESSURE + 2 * j] - hyd[j, HYD_ANNULUS_AREA] * x[PRESSURE + 2 * j + 1]


@kernel
def coulomb_force(hyd, j, v):
    """Coulomb friction (N) at piston speed `v` (m/s), smoothed through zero."""
    return hyd[j, HYD_COULOMB] * math.tanh(v / COULOMB_SPEED_M_S)


@kernel
def chamber_volumes(hyd, j, length, length_min, length_max):
    """Oil volumes (m³) of chambers A and B at cylinder length `length` (m), its stroke between the two ends."""
    return (hyd[j, HYD_DEAD_VOLUME_A] + hyd[j, HYD_PISTON_AREA] * max(length - length_min, 0.0),
            hyd[j, HYD_DEAD_VOLUME_B] + hyd[j, HYD_ANNULUS_AREA] * max(length_max - length, 0.0))


@kernel
def _burst_hoses(x, sc, hyd, work, j):
    """A burst hose between the valve and a cylinder port (HYD_BURST_*; 0 while whole): what the valve sends into
    that line is lost, and the chamber vents through the burst and the spool's own way to tank, both behind the
    port's holding valve where it has one (which shuts when its pilot pressure falls, as the pipe-rupture
    protection it also is)."""
    pa, pb, p_t = x[PRESSURE + 2 * j], x[PRESSURE + 2 * j + 1], sc[P_TANK]
    if hyd[j, HYD_BURST_A] > 0.0:
        k = hyd[j, HYD_BURST_A] + work[WORK_K_OUT_A, j]
        if hyd[j, HYD_OVERCENTRE] > 0.5:
            k = series_gain(k, holding_valve_opening(sc, pa, pb) * hyd[j, HYD_OC_GAIN])
        work[WORK_QA, j] = -orifice(k, pa - p_t)
    if hyd[j, HYD_BURST_B] > 0.0:
        if hyd[j, HYD_REGENERATIVE] > 0.5 and x[SPOOL + j] > 0.0:   # the rod side's oil no longer reaches A
            work[WORK_QA, j] -= max(work[WORK_QB, j], 0.0)
        k = hyd[j, HYD_BURST_B] + work[WORK_K_OUT_B, j]
        if hyd[j, HYD_OVERCENTRE] > 0.5 and hyd[j, HYD_REGENERATIVE] > 0.5:
            k = series_gain(k, holding_valve_opening(sc, pb, pa) * hyd[j, HYD_OC_GAIN])
        work[WORK_QB, j] = orifice(k, pb - p_t)


@kernel
def chamber_rates(x, sc, hyd, work, j, va, vb, v, dx):
    """The chambers' pressure rates (Pa/s) into `dx`: the valve's flows (and a burst hose's) less what the piston
    displaces at speed `v` (m/s), over the oil springs of volumes va, vb (m³); the piston's power into the
    actuators' energy."""
    _burst_hoses(x, sc, hyd, work, j)
    bulk = sc[BULK]
    dx[PRESSURE + 2 * j] = bulk / va * (work[WORK_QA, j] - hyd[j, HYD_PISTON_AREA] * v)
    dx[PRESSURE + 2 * j + 1] = bulk / vb * (hyd[j, HYD_ANNULUS_AREA] * v - work[WORK_QB, j])
    dx[E_ACTUATORS] += piston_force(x, hyd, j) * v


@kernel
def end_stop(force, q, v, q_min, q_max, k, c):
    """`force` (N or N m) plus an end stop's: stiffness `k` past [q_min, q_max], damping `c` into the stop only."""
    if q < q_min:
        return force + (k * (q_min - q) - c * min(v, 0.0))
    if q > q_max:
        return force - (k * (q - q_max) + c * max(v, 0.0))
    return force


@kernel
def hold_if_locked(hyd, j, q, dx):
    """A locked joint keeps its position (state index `q`, its rate at q + 1) and its chambers their pressures."""
    if hyd[j, HYD_LOCKED] > 0.5:
        dx[q] = dx[q + 1] = dx[PRESSURE + 2 * j] = dx[PRESSURE + 2 * j + 1] = 0.0


@kernel
def _cylinder_side(geo, j, theta, f_h, k_s):
    """The cylinder-side joint angle θ_c = θ + F·K_g/K_s (rad) of link angle `theta`, piston force `f_h` (N) and
    spring `k_s` (N m/rad), with the cylinder's length (m) and K_g (m/rad) there."""
    theta_c = theta
    length, kg = cylinder_length_gain(geo, j, theta_c)
    for _ in range(3):
        theta_c = theta + f_h * kg / k_s
        length, kg = cylinder_length_gain(geo, j, theta_c)
    return theta_c, length, kg


@kernel
def boom_cylinder(x, sc, geo, hyd, lim, work, j, k_s, inertia, dx, aux):
    """The shoulder (j = 1) or elbow (j = 2) cylinder acting through its beam's torsion spring `k_s` (N m/rad),
    damped by the structural damping over the link's `inertia` (kg m²): the pressure rates into `dx`, θ_c and
    the transmitted torque F·K_g into `aux`; returns the torque on the link (N m), end stop included."""
    q = ALPHA if j == 1 else BETA   # the link angle; its rate follows it in the state
    theta, theta_d = x[q], x[q + 1]
    a_a, a_b = hyd[j, HYD_PISTON_AREA], hyd[j, HYD_ANNULUS_AREA]
    f_h = piston_force(x, hyd, j)
    theta_c, length, kg = _cylinder_side(geo, j, theta, f_h, k_s)
    work[WORK_LENGTH, j] = length
    va, vb = chamber_volumes(hyd, j, length, hyd[j, HYD_LENGTH_MIN], hyd[j, HYD_LENGTH_MAX])
    k_h = sc[BULK] * (a_a * a_a / va + a_b * a_b / vb)
    q_term = sc[BULK] * (a_a * work[WORK_QA, j] / va + a_b * work[WORK_QB, j] / vb)
    xdot = (kg * theta_d + kg * kg / k_s * q_term) / (1.0 + kg * kg * k_h / k_s)
    friction = sc[VISC] * xdot + coulomb_force(hyd, j, xdot)
    c_s = 2.0 * sc[ZETA_S] * math.sqrt(k_s * inertia)
    tau = (f_h - friction) * kg - c_s * (theta_d - xdot / kg)
    tau = end_stop(tau, theta_c, theta_d, lim[j, LIM_MIN], lim[j, LIM_MAX], sc[K_STOP], STOP_DAMPING_S * sc[K_STOP])
    chamber_rates(x, sc, hyd, work, j, va, vb, xdot, dx)
    aux[AUX_THETA_C_SHOULDER + j - 1], aux[AUX_TORQUE_SHOULDER + j - 1] = theta_c, f_h * kg   # shoulder, elbow
    return tau
