"""The crane plant's equations, compiled with numba: state in, next state out.

Coordinates: shoulder link angle α and elbow link angle β (rad, the beams'
real angles, deflection included), extension L2 (m), slew ψ (rad); per
actuator (slew, shoulder, elbow, extension) the two chamber pressures (Pa) and
the spool position and velocity (fraction of stroke). The cylinder acts on its
beam through the beam's lumped torsion spring (Münzer §2.3): with a massless
cylinder side, the transmitted torque F·K_g equals the spring torque, so the
cylinder-side joint angle θ_c = θ + F·K_g/K_s follows algebraically and the
cylinder speed from differentiating that balance; the joint sensors see θ_c,
the tool centre follows θ. The 2×2 mass matrix is that of eq. 2.13-2.15
(rods L1, L2, point load); Coriolis and centrifugal terms are left out (joint
rates stay below ~0.2 rad/s, where they are under 1 % of gravity). The
extension is a rigid prismatic joint carrying its moving sections and the load.

The beams' centres of mass sit at fractions c1, c2 of their lengths (½ for
Münzer's rods). The payload is either rigid at the tool centre or hangs on an
elastic rope (a pendulum in the crane's plane; the rope goes slack under
compression), its tension fed back to the joints through the Jacobian. A
locked joint (slew or extension) keeps its start position.

Valves: spool as a critically damped 2nd-order element with a rate limit and
an overlap (dead-band); pressure-compensated meter-in through the flow
characteristic, meter-out through an orifice sized for the rated flow, the
end cushions throttling the outlet over the last few centimetres of stroke, the
over-centre valve in series on the load side when lowering (opened by its own
pressure plus the pilot ratio times the rod-side pressure), regeneration when
extending the telescope, through a second holding valve on the rod side (the
two-direction one) where the telescope has over-centre valves. Or an
uncompensated 4/3 orifice valve (Villa Escusol's). Supply: a fixed pump with
load-sensing regulation; when the demand exceeds the pump, the pump pressure
sags until the compensated flows add up to the pump flow, so the most loaded
section loses its flow first. Or a constant-pressure source.

Scheme: fixed-step semi-implicit Euler at `dt` (0.2 ms by default). The
stiffest parts are the orifices' laminar region around zero pressure drop and
the oil springs of nearly empty chambers (time constants ≥ ~1 ms with the
default volumes); 0.2 ms keeps every mode inside the stability region (results
agree with 0.1 ms steps to ~1e-3), and at ~0.5 µs per compiled step, 50 steps
per 10 ms rig tick run far faster than real time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cranehil.model.cylinder import QUADRANGLE_STEP_RAD, quadrangle_length

# state layout
ALPHA, ALPHA_D, BETA, BETA_D, EXT, EXT_D, SLEW, SLEW_D = range(8)
PRESSURE = 8          # 8 + 2j: chamber A, 9 + 2j: chamber B
SPOOL = 16            # 16 + j
SPOOL_D = 20          # 20 + j
E_PUMP, E_ACTUATORS = 24, 25
PAY_X, PAY_Y, PAY_VX, PAY_VY = 26, 27, 28, 29   # payload on a rope (in the crane's plane, m and m/s)
E_LOAD_SENSING = 30   # ∫ p_pump · (flow drawn) dt: what a load-sensing variable pump would deliver (J)
N_STATE = 31

# scalar parameters
(L1, M1, M2, M_EXT, LOAD, J_SLEW, K_SHOULDER, EI_EXT, ZETA_S, K_STOP, BULK, VISC, Q_PUMP, RELIEF, MARGIN,
 P_TANK, DP_COMP, DP_MO, WN, ZETA_V, RATE, OC_PILOT, OC_CRACK, OC_SPAN, OC_DP, GRAV, C1, C2, SUPPLY_P, ROPE_L,
 ROPE_K, ROPE_C, M_PAYLOAD, CUSHION_L, CUSHION_MIN) = range(35)
N_SCALARS = 35

# auxiliary outputs
(AUX_THETA_C_SHOULDER, AUX_THETA_C_ELBOW, AUX_TORQUE_SHOULDER, AUX_TORQUE_ELBOW, AUX_PUMP_PRESSURE,
 AUX_PUMP_DELIVERED, AUX_FLOW0, AUX_FLOW1, AUX_FLOW2, AUX_FLOW3) = range(10)
N_AUX = 10

# per-actuator tables: geometry [kind, a, b, offset, sign, gear, β3..β7, l3..l7]; hydraulics [A_A, A_B, regen,
# V0A, V0B, Lmin, Lmax, coulomb, has_oc, locked]; flow [db_e, db_r, e0..e3, r0..r3, rated, orifice, k_orifice];
# limits [min, max]
KIND_PIVOT, KIND_ROTARY, KIND_LINEAR, KIND_QUADRANGLE = 0, 1, 2, 3
N_GEO, N_HYD, N_FLOW = 16, 10, 13
LAMINAR_PA = 1e5      # orifices turn laminar below 1 bar drop

_quadrangle_length = njit(cache=True)(quadrangle_length)


@njit(cache=True)
def cylinder_length_gain(geo, j, theta):
    kind = geo[j, 0]
    if kind == KIND_PIVOT:
        a, b = geo[j, 1], geo[j, 2]
        e = geo[j, 4] * theta + geo[j, 3]
        length = math.sqrt(a * a + b * b - 2.0 * a * b * math.cos(e))
        return length, geo[j, 4] * a * b * math.sin(e) / length
    if kind == KIND_QUADRANGLE:
        g = geo[j]
        h = QUADRANGLE_STEP_RAD
        length = _quadrangle_length(theta, g[6], g[7], g[8], g[9], g[10], g[11], g[12], g[13], g[14], g[15])
        up = _quadrangle_length(theta + h, g[6], g[7], g[8], g[9], g[10], g[11], g[12], g[13], g[14], g[15])
        down = _quadrangle_length(theta - h, g[6], g[7], g[8], g[9], g[10], g[11], g[12], g[13], g[14], g[15])
        return length, (up - down) / (2.0 * h)
    if kind == KIND_ROTARY:
        return geo[j, 5] * theta, geo[j, 5]
    return theta, 1.0


@njit(cache=True)
def nominal_flow(flow, j, s):
    """Signed flow (m³/s, + extend) of the flow-control spool at position s."""
    if s >= 0.0:
        db = flow[j, 0]
        if s <= db:
            return 0.0
        x = min((s - db) / (1.0 - db), 1.0)
        return max(flow[j, 2] + x * (flow[j, 3] + x * (flow[j, 4] + x * flow[j, 5])), 0.0)
    db = flow[j, 1]
    if -s <= db:
        return 0.0
    x = min((-s - db) / (1.0 - db), 1.0)
    return -max(flow[j, 6] + x * (flow[j, 7] + x * (flow[j, 8] + x * flow[j, 9])), 0.0)


@njit(cache=True)
def orifice(k, dp):
    """Turbulent orifice flow k·√Δp, linear below LAMINAR_PA so the flow is smooth through zero."""
    if dp >= LAMINAR_PA:
        return k * math.sqrt(dp)
    if dp <= -LAMINAR_PA:
        return -k * math.sqrt(-dp)
    return k * dp / math.sqrt(LAMINAR_PA)


@njit(cache=True)
def cushion(sc, hyd, j, s, length):
    """End cushion: the outlet's opening shrinks to CUSHION_MIN over the last CUSHION_L of the stroke the
    piston moves towards (1 elsewhere, for the slew motor, and before the first step has set `length`)."""
    if j == 0 or sc[CUSHION_L] <= 0.0 or length <= 0.0:
        return 1.0
    left = hyd[j, 6] - length if s > 0.0 else length - hyd[j, 5]
    return sc[CUSHION_MIN] + (1.0 - sc[CUSHION_MIN]) * min(max(left / sc[CUSHION_L], 0.0), 1.0)


@njit(cache=True)
def compensated(q_nom, p_supply, p_port, dp_comp):
    if p_supply <= p_port:
        return 0.0
    return q_nom * min(1.0, math.sqrt((p_supply - p_port) / dp_comp))


@njit(cache=True)
def supply_pressure(sc, q_noms, p_ins, active):
    """Pump pressure: load sensing, or where the compensated flows meet the pump flow when it runs short; or
    the constant-pressure source's."""
    if sc[SUPPLY_P] > 0.0:
        return sc[SUPPLY_P]
    p_max = -1.0
    for j in range(4):
        if active[j] > 0.5 and p_ins[j] > p_max:
            p_max = p_ins[j]
    if p_max < 0.0:
        return sc[P_TANK] + sc[MARGIN]
    target = min(p_max + sc[MARGIN], sc[RELIEF])
    total = 0.0
    for j in range(4):
        if active[j] > 0.5:
            total += compensated(q_noms[j], target, p_ins[j], sc[DP_COMP])
    if total <= sc[Q_PUMP]:
        return target
    lo, hi = sc[P_TANK], target
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        total = 0.0
        for j in range(4):
            if active[j] > 0.5:
                total += compensated(q_noms[j], mid, p_ins[j], sc[DP_COMP])
        if total > sc[Q_PUMP]:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


@njit(cache=True)
def derivatives(x, sc, geo, hyd, flow, lim, u, dx, aux, work):
    l1, m1, m2, ml = sc[L1], sc[M1], sc[M2], sc[LOAD]
    alpha, beta, l2 = x[ALPHA], x[BETA], x[EXT]
    g = sc[GRAV]
    bulk = sc[BULK]
    # valve flows, supply first
    q_noms, p_ins, qa, qb = work[0], work[1], work[2], work[3]   # qa: into chamber A, qb: out of chamber B
    active, lengths = work[4], work[6]   # active: 1.0 where a section draws flow; lengths: the last step's (m)
    for j in range(4):
        q_noms[j] = p_ins[j] = qa[j] = qb[j] = 0.0
        active[j] = 0.0
    for j in range(4):
        if flow[j, 11] > 0.5:
            continue  # orifice valves are not load-sensed
        q = nominal_flow(flow, j, x[SPOOL + j])
        pa, pb = x[PRESSURE + 2 * j], x[PRESSURE + 2 * j + 1]
        if q > 0.0:
            q_noms[j], p_ins[j], active[j] = q, pa, 1.0
        elif q < 0.0:
            q_noms[j], p_ins[j], active[j] = -q, pb, 1.0
    p_pump = supply_pressure(sc, q_noms, p_ins, active)
    aux[AUX_PUMP_PRESSURE] = p_pump
    q_in_total = 0.0
    for j in range(4):
        s = x[SPOOL + j]
        pa, pb = x[PRESSURE + 2 * j], x[PRESSURE + 2 * j + 1]
        if flow[j, 11] > 0.5:  # uncompensated 4/3 spool valve (Villa Escusol eq. 3.51-3.56)
            k_v = flow[j, 12] * abs(s)
            k_out = k_v * cushion(sc, hyd, j, s, lengths[j])
            if s > 0.0:
                qa[j] = orifice(k_v, p_pump - pa)
                qb[j] = orifice(k_out, pb - sc[P_TANK])
                q_in_total += qa[j]
            elif s < 0.0:
                qb[j] = -orifice(k_v, p_pump - pb)
                qa[j] = -orifice(k_out, pa - sc[P_TANK])
                q_in_total -= qb[j]
            active[j] = 1.0 if s != 0.0 else 0.0
            aux[AUX_FLOW0 + j] = qa[j] if s >= 0.0 else qb[j]
            continue
        if active[j] < 0.5:
            continue
        q_in = compensated(q_noms[j], p_pump, p_ins[j], sc[DP_COMP])
        q_in_total += q_in
        k_mo = q_noms[j] / math.sqrt(sc[DP_MO]) * cushion(sc, hyd, j, s, lengths[j])
        if s > 0.0:
            qa[j] = q_in
            if hyd[j, 2] > 0.5:  # regeneration: the rod side returns to A, through the rod-side holding valve
                if hyd[j, 8] > 0.5:  # of a two-direction pair (piloted from A), or straight through the spool
                    opening = min(max((pb + sc[OC_PILOT] * pa - sc[OC_CRACK]) / sc[OC_SPAN], 0.0), 1.0)
                    k_regen = opening * flow[j, 10] / math.sqrt(sc[OC_DP])
                else:
                    k_regen = flow[j, 10] / math.sqrt(sc[DP_MO])
                k_regen *= cushion(sc, hyd, j, s, lengths[j])
                qb[j] = orifice(k_regen, pb - pa)
                qa[j] += qb[j]
            else:
                qb[j] = orifice(k_mo * hyd[j, 1] / hyd[j, 0], pb - sc[P_TANK])
        else:
            qb[j] = -q_in
            k = k_mo * hyd[j, 0] / hyd[j, 1]
            if hyd[j, 8] > 0.5:
                opening = min(max((pa + sc[OC_PILOT] * pb - sc[OC_CRACK]) / sc[OC_SPAN], 0.0), 1.0)
                if opening <= 0.0:
                    k = 0.0
                else:
                    k_oc = opening * flow[j, 10] / math.sqrt(sc[OC_DP])
                    k = 1.0 / math.sqrt(1.0 / (k * k) + 1.0 / (k_oc * k_oc))
            qa[j] = -orifice(k, pa - sc[P_TANK])
        aux[AUX_FLOW0 + j] = q_in if s > 0.0 else -q_in
    for j in range(4):
        if active[j] < 0.5 and flow[j, 11] < 0.5:
            aux[AUX_FLOW0 + j] = 0.0
    aux[AUX_PUMP_DELIVERED] = q_in_total
    # mass matrix and gravity (eq. 2.13-2.15; centres of mass at c1, c2 of the beams as natural_frequency has it)
    c1, c2 = sc[C1], sc[C2]
    cb = math.cos(beta)
    j1, j2 = l1 * l1 * (c1 * c1 + 1.0 / 12.0), l2 * l2 * (c2 * c2 + 1.0 / 12.0)
    m_aa = m1 * j1 + m2 * (l1 * l1 + j2 + 2.0 * c2 * l1 * l2 * cb) + ml * (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * cb)
    m_ab = m2 * (j2 + c2 * l1 * l2 * cb) + ml * (l2 * l2 + l1 * l2 * cb)
    m_bb = m2 * j2 + ml * l2 * l2
    ca, sa = math.cos(alpha), math.sin(alpha)
    cab, sab = math.cos(alpha + beta), math.sin(alpha + beta)
    g_a = g * (m1 * c1 * l1 * ca + m2 * (l1 * ca + c2 * l2 * cab) + ml * (l1 * ca + l2 * cab))
    g_b = g * (m2 * c2 * l2 * cab + ml * l2 * cab)
    # a payload on a rope: an elastic, slack-able rope from the tool centre, its force fed back as generalised forces
    f_x = f_y = 0.0
    if sc[M_PAYLOAD] > 0.0:
        dxr, dyr = x[PAY_X] - (l1 * ca + l2 * cab), x[PAY_Y] - (l1 * sa + l2 * sab)
        dist = math.sqrt(dxr * dxr + dyr * dyr)
        if dist > sc[ROPE_L]:
            vx = -(l1 * sa + l2 * sab) * x[ALPHA_D] - l2 * sab * x[BETA_D] + cab * x[EXT_D]
            vy = (l1 * ca + l2 * cab) * x[ALPHA_D] + l2 * cab * x[BETA_D] + sab * x[EXT_D]
            stretch_rate = ((x[PAY_VX] - vx) * dxr + (x[PAY_VY] - vy) * dyr) / dist
            tension = max(sc[ROPE_K] * (dist - sc[ROPE_L]) + sc[ROPE_C] * stretch_rate, 0.0)
            f_x, f_y = tension * dxr / dist, tension * dyr / dist   # on the tool centre, towards the payload
        dx[PAY_X], dx[PAY_Y] = x[PAY_VX], x[PAY_VY]
        dx[PAY_VX] = -f_x / sc[M_PAYLOAD]
        dx[PAY_VY] = -f_y / sc[M_PAYLOAD] - g
    # shoulder (j = 1) and elbow (j = 2): cylinder through the beam spring
    torques = work[5]
    for k in range(2):
        j = k + 1
        theta = x[ALPHA] if k == 0 else x[BETA]
        theta_d = x[ALPHA_D] if k == 0 else x[BETA_D]
        k_s = sc[K_SHOULDER] if k == 0 else 3.0 * sc[EI_EXT] / l2
        a_a, a_b = hyd[j, 0], hyd[j, 1]
        pa, pb = x[PRESSURE + 2 * j], x[PRESSURE + 2 * j + 1]
        f_h = a_a * pa - a_b * pb
        theta_c = theta
        length, kg = cylinder_length_gain(geo, j, theta_c)
        for _ in range(3):
            theta_c = theta + f_h * kg / k_s
            length, kg = cylinder_length_gain(geo, j, theta_c)
        lengths[j] = length
        va = hyd[j, 3] + a_a * max(length - hyd[j, 5], 0.0)
        vb = hyd[j, 4] + a_b * max(hyd[j, 6] - length, 0.0)
        k_h = bulk * (a_a * a_a / va + a_b * a_b / vb)
        q_term = bulk * (a_a * qa[j] / va + a_b * qb[j] / vb)
        xdot = (kg * theta_d + kg * kg / k_s * q_term) / (1.0 + kg * kg * k_h / k_s)
        friction = sc[VISC] * xdot + hyd[j, 7] * math.tanh(xdot / 0.005)
        tau = (f_h - friction) * kg
        i_jj = m_aa if k == 0 else m_bb
        c_s = 2.0 * sc[ZETA_S] * math.sqrt(k_s * i_jj)
        tau -= c_s * (theta_d - xdot / kg)
        if theta_c < lim[j, 0]:
            tau += sc[K_STOP] * (lim[j, 0] - theta_c) - 0.2 * sc[K_STOP] * min(theta_d, 0.0)
        elif theta_c > lim[j, 1]:
            tau -= sc[K_STOP] * (theta_c - lim[j, 1]) + 0.2 * sc[K_STOP] * max(theta_d, 0.0)
        torques[k] = tau
        dx[PRESSURE + 2 * j] = bulk / va * (qa[j] - a_a * xdot)
        dx[PRESSURE + 2 * j + 1] = bulk / vb * (a_b * xdot - qb[j])
        if k == 0:
            aux[AUX_THETA_C_SHOULDER], aux[AUX_TORQUE_SHOULDER] = theta_c, f_h * kg
        else:
            aux[AUX_THETA_C_ELBOW], aux[AUX_TORQUE_ELBOW] = theta_c, f_h * kg
        dx[E_ACTUATORS] += f_h * xdot
    ra = torques[0] - g_a + f_x * -(l1 * sa + l2 * sab) + f_y * (l1 * ca + l2 * cab)
    rb = torques[1] - g_b - f_x * l2 * sab + f_y * l2 * cab
    det = m_aa * m_bb - m_ab * m_ab
    dx[ALPHA] = x[ALPHA_D]
    dx[BETA] = x[BETA_D]
    dx[ALPHA_D] = (m_bb * ra - m_ab * rb) / det
    dx[BETA_D] = (m_aa * rb - m_ab * ra) / det
    # extension (j = 3): rigid prismatic joint with its moving sections and the load
    j = 3
    a_a, a_b = hyd[j, 0], hyd[j, 1]
    pa, pb = x[PRESSURE + 2 * j], x[PRESSURE + 2 * j + 1]
    v = x[EXT_D]
    m3 = sc[M_EXT] + ml
    f = a_a * pa - a_b * pb - sc[VISC] * v - hyd[j, 7] * math.tanh(v / 0.005) - m3 * g * sab + f_x * cab + f_y * sab
    k_end = 50.0 * sc[K_STOP]   # N/m; damped at half critical, which keeps the explicit step stable
    c_end = math.sqrt(k_end * m3)
    if l2 < lim[j, 0]:
        f += k_end * (lim[j, 0] - l2) - c_end * min(v, 0.0)
    elif l2 > lim[j, 1]:
        f -= k_end * (l2 - lim[j, 1]) + c_end * max(v, 0.0)
    dx[EXT] = v
    dx[EXT_D] = f / m3
    lengths[j] = l2
    va = hyd[j, 3] + a_a * max(l2 - lim[j, 0], 0.0)
    vb = hyd[j, 4] + a_b * max(lim[j, 1] - l2, 0.0)
    dx[PRESSURE + 2 * j] = bulk / va * (qa[j] - a_a * v)
    dx[PRESSURE + 2 * j + 1] = bulk / vb * (a_b * v - qb[j])
    dx[E_ACTUATORS] += (a_a * pa - a_b * pb) * v
    if hyd[j, 9] > 0.5:
        dx[EXT] = dx[EXT_D] = dx[PRESSURE + 2 * j] = dx[PRESSURE + 2 * j + 1] = 0.0
    # slew (j = 0): hydraulic motor, constant chamber volumes
    j = 0
    gear = geo[j, 5]
    reach = l1 * ca + l2 * cab
    inertia = sc[J_SLEW] + m1 * (l1 * ca) ** 2 * (c1 * c1 + 1.0 / 12.0) \
        + m2 * (l1 * ca + c2 * l2 * cab) ** 2 + ml * reach * reach
    pa, pb = x[PRESSURE + 0], x[PRESSURE + 1]
    w = x[SLEW_D]
    xdot = gear * w
    tau = (hyd[j, 0] * pa - hyd[j, 1] * pb - sc[VISC] * xdot - hyd[j, 7] * math.tanh(xdot / 0.005)) * gear
    if x[SLEW] < lim[j, 0]:
        tau += sc[K_STOP] * (lim[j, 0] - x[SLEW]) - 0.2 * sc[K_STOP] * min(w, 0.0)
    elif x[SLEW] > lim[j, 1]:
        tau -= sc[K_STOP] * (x[SLEW] - lim[j, 1]) + 0.2 * sc[K_STOP] * max(w, 0.0)
    dx[SLEW] = w
    dx[SLEW_D] = tau / inertia
    dx[PRESSURE + 0] = bulk / hyd[j, 3] * (qa[j] - hyd[j, 0] * xdot)
    dx[PRESSURE + 1] = bulk / hyd[j, 4] * (hyd[j, 1] * xdot - qb[j])
    dx[E_ACTUATORS] += (hyd[j, 0] * pa - hyd[j, 1] * pb) * xdot
    if hyd[j, 9] > 0.5:
        dx[SLEW] = dx[SLEW_D] = dx[PRESSURE + 0] = dx[PRESSURE + 1] = 0.0
    # spools: 2nd order towards the (already delayed) reference, rate limited in `advance`
    for j in range(4):
        dx[SPOOL + j] = x[SPOOL_D + j]
        dx[SPOOL_D + j] = sc[WN] * sc[WN] * (u[j] - x[SPOOL + j]) - 2.0 * sc[ZETA_V] * sc[WN] * x[SPOOL_D + j]
    dx[E_PUMP] = p_pump * (q_in_total if sc[SUPPLY_P] > 0.0 else sc[Q_PUMP])
    dx[E_LOAD_SENSING] = p_pump * q_in_total


@njit(cache=True)
def advance(x, sc, geo, hyd, flow, lim, u, dt, steps, aux):
    """Integrate `steps` fixed steps of `dt` in place (semi-implicit Euler: rates first, then positions)."""
    dx = np.zeros(N_STATE)
    work = np.zeros((7, 4))
    for _ in range(steps):
        dx[:] = 0.0
        derivatives(x, sc, geo, hyd, flow, lim, u, dx, aux, work)
        for i in (ALPHA_D, BETA_D, EXT_D, SLEW_D, PAY_VX, PAY_VY):
            x[i] += dx[i] * dt
        x[ALPHA] += x[ALPHA_D] * dt
        x[BETA] += x[BETA_D] * dt
        x[EXT] += x[EXT_D] * dt
        x[SLEW] += x[SLEW_D] * dt
        x[PAY_X] += x[PAY_VX] * dt
        x[PAY_Y] += x[PAY_VY] * dt
        for i in range(PRESSURE, PRESSURE + 8):
            x[i] = min(max(x[i] + dx[i] * dt, 0.0), 1.2 * sc[RELIEF])
        for j in range(4):
            v = x[SPOOL_D + j] + dx[SPOOL_D + j] * dt
            v = min(max(v, -sc[RATE]), sc[RATE])
            x[SPOOL_D + j] = v
            x[SPOOL + j] = min(max(x[SPOOL + j] + v * dt, -1.0), 1.0)
        x[E_PUMP] += dx[E_PUMP] * dt
        x[E_ACTUATORS] += dx[E_ACTUATORS] * dt
        x[E_LOAD_SENSING] += dx[E_LOAD_SENSING] * dt
