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

from cranehil.model.cylinder import QUADRANGLE_STEP_RAD, quadrangle_length
from cranehil.runtime.jit import njit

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

# per-actuator tables, one row per joint (slew, shoulder, elbow, extension); flags are 1.0 (yes) or 0.0
# geometry `geo`: how the cylinder's length follows its joint angle
KIND_PIVOT, KIND_ROTARY, KIND_LINEAR, KIND_QUADRANGLE = 0, 1, 2, 3
GEO_KIND = 0          # KIND_*
GEO_PIVOT_A = 1       # pivot: the cylinder's mounting points' distances from the joint (m)
GEO_PIVOT_B = 2
GEO_OFFSET = 3        # pivot: the inside angle is sign · joint angle + offset (rad)
GEO_SIGN = 4
GEO_GEAR = 5          # rotary: the drive's gear (m/rad)
GEO_QUADRANGLE = 6    # quadrangle: 6..15, β3..β7 (rad) then l3..l7 (m), in quadrangle_length's order
N_QUADRANGLE = 10
N_GEO = GEO_QUADRANGLE + N_QUADRANGLE
# hydraulics `hyd`
HYD_PISTON_AREA = 0   # chamber A (m²)
HYD_ANNULUS_AREA = 1  # chamber B, the rod side (m²)
HYD_REGENERATIVE = 2  # flag: extending returns the rod side's oil to chamber A
HYD_DEAD_VOLUME_A = 3  # chamber A's volume with the piston at its end (m³)
HYD_DEAD_VOLUME_B = 4
HYD_LENGTH_MIN = 5    # cylinder length at the joint's end stops (m)
HYD_LENGTH_MAX = 6
HYD_COULOMB = 7       # Coulomb friction (N)
HYD_OVERCENTRE = 8    # flag: an over-centre valve holds the load side
HYD_LOCKED = 9        # flag: the joint keeps its start position
HYD_OC_GAIN = 10      # a holding valve's orifice gain fully open (m³/s/√Pa)
HYD_BURST_A = 11      # a burst hose at port A: its orifice gain (m³/s/√Pa); 0 while the hose is whole
HYD_BURST_B = 12
N_HYD = 13
# flow `flow`: the valve section
FLOW_DEADBAND_EXT = 0   # spool travel (fraction) without flow, extending
FLOW_DEADBAND_RET = 1   # the same retracting
FLOW_CURVE_EXT = 2      # 2..5: c0..c3 (m³/s) of the flow over the travel past the dead-band, extending
FLOW_CURVE_RET = 6      # 6..9: the same retracting
N_CURVE = 4
FLOW_RATED = 10         # rated flow (m³/s), which sizes the meter-out, holding-valve and regeneration orifices
FLOW_ORIFICE_VALVE = 11  # flag: an uncompensated 4/3 orifice valve instead of a compensated section
FLOW_ORIFICE_GAIN = 12  # that valve's orifice gain at full stroke (m³/s/√Pa)
N_FLOW = 13
# limits `lim`: the joint's end stops (rad; m for the extension)
LIM_MIN, LIM_MAX = 0, 1
N_LIM = 2

# scratch rows of `work` (N_WORK × 4, a column per joint); `advance` keeps it from step to step
WORK_Q_NOM = 0        # a compensated section's nominal flow, unsigned (m³/s)
WORK_P_IN = 1         # the pressure of the port it feeds (Pa)
WORK_QA = 2           # flow into chamber A (m³/s)
WORK_QB = 3           # flow out of chamber B (m³/s)
WORK_ACTIVE = 4       # flag: the section draws flow
WORK_LENGTH = 5       # the cylinder's length at the last step (m; 0 before the first)
WORK_K_OUT_A = 6      # the spool's meter-out gain from port A to tank (m³/s/√Pa; 0 while it does not connect them)
WORK_K_OUT_B = 7
N_WORK = 8

LAMINAR_PA = 1e5      # orifices turn laminar below 1 bar drop
COULOMB_SPEED_M_S = 0.005   # Coulomb friction is smoothed as tanh(v / this)
STOP_DAMPING_S = 0.2  # the angular end stops' damping per unit stiffness (s)
EXT_STOP_GAIN = 50.0  # the extension's end-stop stiffness (N/m) per unit K_STOP (N m/rad)

# The kernels allocate nothing and only index the arrays they are given, so they are compiled without numba's
# reference counting: its pruning keeps the counts around every call that may raise (a division by zero), which
# in a kernel split into functions would double the step's time. `advance`, which allocates, keeps them.
_kernel = njit(cache=True, _nrt=False)
_quadrangle_length = _kernel(quadrangle_length)


# -- geometry and valve elements ------------------------------------------------------------------------------------

@_kernel
def _quadrangle(g, theta):
    """Cylinder length (m) of a quadrangle drive, its geometry row `g`, at joint angle `theta` (rad)."""
    q = GEO_QUADRANGLE
    return _quadrangle_length(theta, g[q], g[q + 1], g[q + 2], g[q + 3], g[q + 4], g[q + 5], g[q + 6], g[q + 7],
                              g[q + 8], g[q + 9])


@_kernel
def cylinder_length_gain(geo, j, theta):
    """Cylinder length (m) at joint angle `theta` (rad) and its gain K_g = dL/dθ (m/rad)."""
    kind = geo[j, GEO_KIND]
    if kind == KIND_PIVOT:
        a, b, sign = geo[j, GEO_PIVOT_A], geo[j, GEO_PIVOT_B], geo[j, GEO_SIGN]
        e = sign * theta + geo[j, GEO_OFFSET]
        length = math.sqrt(a * a + b * b - 2.0 * a * b * math.cos(e))
        return length, sign * a * b * math.sin(e) / length
    if kind == KIND_QUADRANGLE:
        g, h = geo[j], QUADRANGLE_STEP_RAD
        return _quadrangle(g, theta), (_quadrangle(g, theta + h) - _quadrangle(g, theta - h)) / (2.0 * h)
    if kind == KIND_ROTARY:
        return geo[j, GEO_GEAR] * theta, geo[j, GEO_GEAR]
    return theta, 1.0


@_kernel
def _opened_flow(flow, j, travel, deadband, curve):
    """Unsigned flow (m³/s) of one direction of the flow characteristic (columns `deadband`, `curve`) at spool
    travel `travel` (fraction, ≥ 0)."""
    db = flow[j, deadband]
    if travel <= db:
        return 0.0
    x = min((travel - db) / (1.0 - db), 1.0)
    return max(flow[j, curve] + x * (flow[j, curve + 1] + x * (flow[j, curve + 2] + x * flow[j, curve + 3])), 0.0)


@_kernel
def nominal_flow(flow, j, s):
    """Signed flow (m³/s, + extend) of the flow-control spool at position s."""
    if s >= 0.0:
        return _opened_flow(flow, j, s, FLOW_DEADBAND_EXT, FLOW_CURVE_EXT)
    return -_opened_flow(flow, j, -s, FLOW_DEADBAND_RET, FLOW_CURVE_RET)


@_kernel
def orifice(k, dp):
    """Turbulent orifice flow k·√Δp, linear below LAMINAR_PA so the flow is smooth through zero."""
    if dp >= LAMINAR_PA:
        return k * math.sqrt(dp)
    if dp <= -LAMINAR_PA:
        return -k * math.sqrt(-dp)
    return k * dp / math.sqrt(LAMINAR_PA)


@_kernel
def _series(k1, k2):
    """Two orifices (gains m³/s/√Pa) in series: one gain; 0 if either is shut."""
    if k1 <= 0.0 or k2 <= 0.0:
        return 0.0
    return 1.0 / math.sqrt(1.0 / (k1 * k1) + 1.0 / (k2 * k2))


@_kernel
def cushion(sc, hyd, j, s, length):
    """End cushion: the outlet's opening shrinks to CUSHION_MIN over the last CUSHION_L of the stroke the
    piston moves towards (1 elsewhere, for the slew motor, and before the first step has set `length`)."""
    if j == 0 or sc[CUSHION_L] <= 0.0 or length <= 0.0:
        return 1.0
    left = hyd[j, HYD_LENGTH_MAX] - length if s > 0.0 else length - hyd[j, HYD_LENGTH_MIN]
    return sc[CUSHION_MIN] + (1.0 - sc[CUSHION_MIN]) * min(max(left / sc[CUSHION_L], 0.0), 1.0)


@_kernel
def _holding_valve_opening(sc, p_load, p_pilot):
    """Opening (0..1) of an over-centre valve: its own load pressure plus the pilot ratio times the pilot's (Pa)."""
    return min(max((p_load + sc[OC_PILOT] * p_pilot - sc[OC_CRACK]) / sc[OC_SPAN], 0.0), 1.0)


@_kernel
def compensated(q_nom, p_supply, p_port, dp_comp):
    """Meter-in flow (m³/s) of a compensated section: `q_nom` while the supply is `dp_comp` (Pa) or more above the
    port's pressure, less below that."""
    if p_supply <= p_port:
        return 0.0
    return q_nom * min(1.0, math.sqrt((p_supply - p_port) / dp_comp))


@_kernel
def _supply_drawn(sc, work, p_supply):
    """The flow (m³/s) the compensated sections in `work` draw at supply pressure `p_supply` (Pa)."""
    total = 0.0
    for j in range(4):
        if work[WORK_ACTIVE, j] > 0.5:
            total += compensated(work[WORK_Q_NOM, j], p_supply, work[WORK_P_IN, j], sc[DP_COMP])
    return total


@_kernel
def supply_pressure(sc, work):
    """Pump pressure (Pa) for the sections' demands in `work`: load sensing, or where the compensated flows meet
    the pump flow when it runs short; or the constant-pressure source's."""
    if sc[SUPPLY_P] > 0.0:
        return sc[SUPPLY_P]
    p_max = -1.0
    for j in range(4):
        if work[WORK_ACTIVE, j] > 0.5 and work[WORK_P_IN, j] > p_max:
            p_max = work[WORK_P_IN, j]
    if p_max < 0.0:
        return sc[P_TANK] + sc[MARGIN]
    target = min(p_max + sc[MARGIN], sc[RELIEF])
    if _supply_drawn(sc, work, target) <= sc[Q_PUMP]:
        return target
    lo, hi = sc[P_TANK], target
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if _supply_drawn(sc, work, mid) > sc[Q_PUMP]:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


# -- valves: the chambers' flows -------------------------------------------------------------------------------------

@_kernel
def _demands(x, flow, work):
    """Clear the chamber flows; each compensated section's nominal flow, the pressure of the port it feeds and
    whether it draws flow into `work` (orifice valves are not load-sensed)."""
    for j in range(4):
        work[WORK_Q_NOM, j] = work[WORK_P_IN, j] = work[WORK_QA, j] = work[WORK_QB, j] = 0.0
        work[WORK_ACTIVE, j] = work[WORK_K_OUT_A, j] = work[WORK_K_OUT_B, j] = 0.0
        if flow[j, FLOW_ORIFICE_VALVE] > 0.5:
            continue
        q = nominal_flow(flow, j, x[SPOOL + j])
        if q > 0.0:
            work[WORK_Q_NOM, j], work[WORK_P_IN, j], work[WORK_ACTIVE, j] = q, x[PRESSURE + 2 * j], 1.0
        elif q < 0.0:
            work[WORK_Q_NOM, j], work[WORK_P_IN, j], work[WORK_ACTIVE, j] = -q, x[PRESSURE + 2 * j + 1], 1.0


@_kernel
def _orifice_valve(x, sc, hyd, flow, work, aux, j, p_pump):
    """Uncompensated 4/3 spool valve (Villa Escusol eq. 3.51-3.56): meter-in from the supply at `p_pump` (Pa),
    meter-out to tank, both opening with the spool. Returns the flow drawn from the supply (m³/s)."""
    s, pa, pb = x[SPOOL + j], x[PRESSURE + 2 * j], x[PRESSURE + 2 * j + 1]
    qa, qb = work[WORK_QA], work[WORK_QB]
    k_v = flow[j, FLOW_ORIFICE_GAIN] * abs(s)
    k_out = k_v * cushion(sc, hyd, j, s, work[WORK_LENGTH, j])
    q_in = 0.0
    if s > 0.0:
        qa[j] = orifice(k_v, p_pump - pa)
        qb[j] = orifice(k_out, pb - sc[P_TANK])
        q_in, work[WORK_K_OUT_B, j] = qa[j], k_out
    elif s < 0.0:
        qb[j] = -orifice(k_v, p_pump - pb)
        qa[j] = -orifice(k_out, pa - sc[P_TANK])
        q_in, work[WORK_K_OUT_A, j] = -qb[j], k_out
    work[WORK_ACTIVE, j] = 1.0 if s != 0.0 else 0.0
    aux[AUX_FLOW0 + j] = qa[j] if s >= 0.0 else qb[j]
    return q_in


@_kernel
def _regeneration_gain(sc, hyd, flow, work, j, s, pa, pb):
    """Orifice gain (m³/s/√Pa) from the rod side back to chamber A when extending: through the rod-side
    holding valve of a two-direction pair (piloted from A), or straight through the spool."""
    if hyd[j, HYD_OVERCENTRE] > 0.5:
        k = _holding_valve_opening(sc, pb, pa) * hyd[j, HYD_OC_GAIN]
    else:
        k = flow[j, FLOW_RATED] / math.sqrt(sc[DP_MO])
    return k * cushion(sc, hyd, j, s, work[WORK_LENGTH, j])


@_kernel
def _lowering_gain(sc, hyd, j, k, pa, pb):
    """Meter-out gain (m³/s/√Pa) out of chamber A when retracting: the spool's `k`, in series with the
    over-centre valve where there is one (opened by pa plus the pilot ratio times pb)."""
    if hyd[j, HYD_OVERCENTRE] > 0.5:
        return _series(k, _holding_valve_opening(sc, pa, pb) * hyd[j, HYD_OC_GAIN])
    return k


@_kernel
def _compensated_valve(x, sc, hyd, flow, work, aux, j, p_pump):
    """Pressure-compensated section drawing flow from the supply at `p_pump` (Pa): meter-in through the flow
    characteristic, meter-out through an orifice sized for the rated flow and throttled by the end cushions,
    the over-centre valve in series when lowering, regeneration when extending where the circuit has it.
    Returns the flow drawn from the supply (m³/s)."""
    s, pa, pb = x[SPOOL + j], x[PRESSURE + 2 * j], x[PRESSURE + 2 * j + 1]
    qa, qb = work[WORK_QA], work[WORK_QB]
    a_a, a_b = hyd[j, HYD_PISTON_AREA], hyd[j, HYD_ANNULUS_AREA]
    q_nom = work[WORK_Q_NOM, j]
    q_in = compensated(q_nom, p_pump, work[WORK_P_IN, j], sc[DP_COMP])
    k_mo = q_nom / math.sqrt(sc[DP_MO]) * cushion(sc, hyd, j, s, work[WORK_LENGTH, j])
    if s > 0.0:
        qa[j] = q_in
        if hyd[j, HYD_REGENERATIVE] > 0.5:
            qb[j] = orifice(_regeneration_gain(sc, hyd, flow, work, j, s, pa, pb), pb - pa)
            qa[j] += qb[j]
        else:
            work[WORK_K_OUT_B, j] = k_mo * a_b / a_a
            qb[j] = orifice(work[WORK_K_OUT_B, j], pb - sc[P_TANK])
    else:
        qb[j] = -q_in
        work[WORK_K_OUT_A, j] = k_mo * a_a / a_b
        qa[j] = -orifice(_lowering_gain(sc, hyd, j, work[WORK_K_OUT_A, j], pa, pb), pa - sc[P_TANK])
    aux[AUX_FLOW0 + j] = q_in if s > 0.0 else -q_in
    return q_in


@_kernel
def _valves(x, sc, hyd, flow, aux, work):
    """The sections' chamber flows into `work`, the pump pressure and the valve flows into `aux`; returns the
    pump pressure (Pa) and the flow drawn from the pump (m³/s)."""
    _demands(x, flow, work)
    p_pump = supply_pressure(sc, work)
    aux[AUX_PUMP_PRESSURE] = p_pump
    q_in_total = 0.0
    for j in range(4):
        if flow[j, FLOW_ORIFICE_VALVE] > 0.5:
            q_in_total += _orifice_valve(x, sc, hyd, flow, work, aux, j, p_pump)
        elif work[WORK_ACTIVE, j] > 0.5:
            q_in_total += _compensated_valve(x, sc, hyd, flow, work, aux, j, p_pump)
        else:
            aux[AUX_FLOW0 + j] = 0.0
    aux[AUX_PUMP_DELIVERED] = q_in_total
    return p_pump, q_in_total


# -- cylinders: forces and pressure rates ----------------------------------------------------------------------------

@_kernel
def _piston_force(x, hyd, j):
    """The chambers' net force on the piston (N, + extending)."""
    return hyd[j, HYD_PISTON_AREA] * x[PRESSURE + 2 * j] - hyd[j, HYD_ANNULUS_AREA] * x[PRESSURE + 2 * j + 1]


@_kernel
def _coulomb(hyd, j, v):
    """Coulomb friction (N) at piston speed `v` (m/s), smoothed through zero."""
    return hyd[j, HYD_COULOMB] * math.tanh(v / COULOMB_SPEED_M_S)


@_kernel
def _chamber_volumes(hyd, j, length, length_min, length_max):
    """Oil volumes (m³) of chambers A and B at cylinder length `length` (m), its stroke between the two ends."""
    return (hyd[j, HYD_DEAD_VOLUME_A] + hyd[j, HYD_PISTON_AREA] * max(length - length_min, 0.0),
            hyd[j, HYD_DEAD_VOLUME_B] + hyd[j, HYD_ANNULUS_AREA] * max(length_max - length, 0.0))


@_kernel
def _burst_hoses(x, sc, hyd, work, j):
    """A burst hose between the valve and a cylinder port (HYD_BURST_*; 0 while whole): what the valve sends into
    that line is lost, and the chamber vents through the burst and the spool's own way to tank, both behind the
    port's holding valve where it has one (which shuts when its pilot pressure falls, as the pipe-rupture
    protection it also is)."""
    pa, pb, p_t = x[PRESSURE + 2 * j], x[PRESSURE + 2 * j + 1], sc[P_TANK]
    if hyd[j, HYD_BURST_A] > 0.0:
        k = hyd[j, HYD_BURST_A] + work[WORK_K_OUT_A, j]
        if hyd[j, HYD_OVERCENTRE] > 0.5:
            k = _series(k, _holding_valve_opening(sc, pa, pb) * hyd[j, HYD_OC_GAIN])
        work[WORK_QA, j] = -orifice(k, pa - p_t)
    if hyd[j, HYD_BURST_B] > 0.0:
        if hyd[j, HYD_REGENERATIVE] > 0.5 and x[SPOOL + j] > 0.0:   # the rod side's oil no longer reaches A
            work[WORK_QA, j] -= max(work[WORK_QB, j], 0.0)
        k = hyd[j, HYD_BURST_B] + work[WORK_K_OUT_B, j]
        if hyd[j, HYD_OVERCENTRE] > 0.5 and hyd[j, HYD_REGENERATIVE] > 0.5:
            k = _series(k, _holding_valve_opening(sc, pb, pa) * hyd[j, HYD_OC_GAIN])
        work[WORK_QB, j] = orifice(k, pb - p_t)


@_kernel
def _chambers(x, sc, hyd, work, j, va, vb, v, dx):
    """The chambers' pressure rates (Pa/s) into `dx`: the valve's flows (and a burst hose's) less what the piston
    displaces at speed `v` (m/s), over the oil springs of volumes va, vb (m³); the piston's power into the
    actuators' energy."""
    _burst_hoses(x, sc, hyd, work, j)
    bulk = sc[BULK]
    dx[PRESSURE + 2 * j] = bulk / va * (work[WORK_QA, j] - hyd[j, HYD_PISTON_AREA] * v)
    dx[PRESSURE + 2 * j + 1] = bulk / vb * (hyd[j, HYD_ANNULUS_AREA] * v - work[WORK_QB, j])
    dx[E_ACTUATORS] += _piston_force(x, hyd, j) * v


@_kernel
def _end_stop(force, q, v, q_min, q_max, k, c):
    """`force` (N or N m) plus an end stop's: stiffness `k` past [q_min, q_max], damping `c` into the stop only."""
    if q < q_min:
        return force + (k * (q_min - q) - c * min(v, 0.0))
    if q > q_max:
        return force - (k * (q - q_max) + c * max(v, 0.0))
    return force


@_kernel
def _hold_if_locked(hyd, j, q, dx):
    """A locked joint keeps its position (state index `q`, its rate at q + 1) and its chambers their pressures."""
    if hyd[j, HYD_LOCKED] > 0.5:
        dx[q] = dx[q + 1] = dx[PRESSURE + 2 * j] = dx[PRESSURE + 2 * j + 1] = 0.0


@_kernel
def _cylinder_side(geo, j, theta, f_h, k_s):
    """The cylinder-side joint angle θ_c = θ + F·K_g/K_s (rad) of link angle `theta`, piston force `f_h` (N) and
    spring `k_s` (N m/rad), with the cylinder's length (m) and K_g (m/rad) there."""
    theta_c = theta
    length, kg = cylinder_length_gain(geo, j, theta_c)
    for _ in range(3):
        theta_c = theta + f_h * kg / k_s
        length, kg = cylinder_length_gain(geo, j, theta_c)
    return theta_c, length, kg


@_kernel
def _boom_cylinder(x, sc, geo, hyd, lim, work, j, k_s, inertia, dx, aux):
    """The shoulder (j = 1) or elbow (j = 2) cylinder acting through its beam's torsion spring `k_s` (N m/rad),
    damped by the structural damping over the link's `inertia` (kg m²): the pressure rates into `dx`, θ_c and
    the transmitted torque F·K_g into `aux`; returns the torque on the link (N m), end stop included."""
    q = ALPHA if j == 1 else BETA   # the link angle; its rate follows it in the state
    theta, theta_d = x[q], x[q + 1]
    a_a, a_b = hyd[j, HYD_PISTON_AREA], hyd[j, HYD_ANNULUS_AREA]
    f_h = _piston_force(x, hyd, j)
    theta_c, length, kg = _cylinder_side(geo, j, theta, f_h, k_s)
    work[WORK_LENGTH, j] = length
    va, vb = _chamber_volumes(hyd, j, length, hyd[j, HYD_LENGTH_MIN], hyd[j, HYD_LENGTH_MAX])
    k_h = sc[BULK] * (a_a * a_a / va + a_b * a_b / vb)
    q_term = sc[BULK] * (a_a * work[WORK_QA, j] / va + a_b * work[WORK_QB, j] / vb)
    xdot = (kg * theta_d + kg * kg / k_s * q_term) / (1.0 + kg * kg * k_h / k_s)
    friction = sc[VISC] * xdot + _coulomb(hyd, j, xdot)
    c_s = 2.0 * sc[ZETA_S] * math.sqrt(k_s * inertia)
    tau = (f_h - friction) * kg - c_s * (theta_d - xdot / kg)
    tau = _end_stop(tau, theta_c, theta_d, lim[j, LIM_MIN], lim[j, LIM_MAX], sc[K_STOP], STOP_DAMPING_S * sc[K_STOP])
    _chambers(x, sc, hyd, work, j, va, vb, xdot, dx)
    aux[AUX_THETA_C_SHOULDER + j - 1], aux[AUX_TORQUE_SHOULDER + j - 1] = theta_c, f_h * kg   # shoulder, elbow
    return tau


# -- mechanics: the links, the payload, the extension and the slew ---------------------------------------------------

@_kernel
def _arm(x, sc):
    """(l1, l2, cos α, sin α, cos(α+β), sin(α+β)): the links' lengths (m) and directions."""
    alpha_beta = x[ALPHA] + x[BETA]
    return sc[L1], x[EXT], math.cos(x[ALPHA]), math.sin(x[ALPHA]), math.cos(alpha_beta), math.sin(alpha_beta)


@_kernel
def _mass_matrix(sc, l2, beta):
    """(m_αα, m_αβ, m_ββ) (kg m²) of eq. 2.13-2.15 at extension `l2` (m) and elbow angle `beta` (rad), the
    centres of mass at c1, c2 of the beams as natural_frequency has it, the load at the tip."""
    l1, m1, m2, ml, c1, c2 = sc[L1], sc[M1], sc[M2], sc[LOAD], sc[C1], sc[C2]
    cb = math.cos(beta)
    j1, j2 = l1 * l1 * (c1 * c1 + 1.0 / 12.0), l2 * l2 * (c2 * c2 + 1.0 / 12.0)
    m_aa = m1 * j1 + m2 * (l1 * l1 + j2 + 2.0 * c2 * l1 * l2 * cb) + ml * (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * cb)
    m_ab = m2 * (j2 + c2 * l1 * l2 * cb) + ml * (l2 * l2 + l1 * l2 * cb)
    return m_aa, m_ab, m2 * j2 + ml * l2 * l2


@_kernel
def _gravity_torques(sc, arm):
    """Gravity's torques (N m) about the shoulder and the elbow."""
    l1, l2, ca, _, cab, _ = arm
    g, m1, m2, ml, c1, c2 = sc[GRAV], sc[M1], sc[M2], sc[LOAD], sc[C1], sc[C2]
    g_a = g * (m1 * c1 * l1 * ca + m2 * (l1 * ca + c2 * l2 * cab) + ml * (l1 * ca + l2 * cab))
    return g_a, g * (m2 * c2 * l2 * cab + ml * l2 * cab)


@_kernel
def _rope(x, sc, arm, dx):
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


@_kernel
def _links(x, sc, arm, mass, tau_a, tau_b, f_x, f_y, dx):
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


@_kernel
def _extension(x, sc, hyd, lim, work, arm, f_x, f_y, dx):
    """The extension (j = 3): a rigid prismatic joint carrying its moving sections and the load, pulled by the
    rope (`f_x`, `f_y`, N); its end stop damped at half critical, which keeps the explicit step stable."""
    j = 3
    _, l2, _, _, cab, sab = arm
    v = x[EXT_D]
    m3 = sc[M_EXT] + sc[LOAD]
    f = _piston_force(x, hyd, j) - sc[VISC] * v - _coulomb(hyd, j, v) - m3 * sc[GRAV] * sab + f_x * cab + f_y * sab
    k_end = EXT_STOP_GAIN * sc[K_STOP]
    f = _end_stop(f, l2, v, lim[j, LIM_MIN], lim[j, LIM_MAX], k_end, math.sqrt(k_end * m3))
    dx[EXT] = v
    dx[EXT_D] = f / m3
    work[WORK_LENGTH, j] = l2
    va, vb = _chamber_volumes(hyd, j, l2, lim[j, LIM_MIN], lim[j, LIM_MAX])
    _chambers(x, sc, hyd, work, j, va, vb, v, dx)
    _hold_if_locked(hyd, j, EXT, dx)


@_kernel
def _slew(x, sc, geo, hyd, lim, work, arm, dx):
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
    tau = (_piston_force(x, hyd, j) - sc[VISC] * xdot - _coulomb(hyd, j, xdot)) * gear
    tau = _end_stop(tau, x[SLEW], w, lim[j, LIM_MIN], lim[j, LIM_MAX], sc[K_STOP], STOP_DAMPING_S * sc[K_STOP])
    dx[SLEW] = w
    dx[SLEW_D] = tau / inertia
    _chambers(x, sc, hyd, work, j, hyd[j, HYD_DEAD_VOLUME_A], hyd[j, HYD_DEAD_VOLUME_B], xdot, dx)
    _hold_if_locked(hyd, j, SLEW, dx)


@_kernel
def _spools(x, sc, u, dx):
    """The spools: 2nd order towards the (already delayed) references `u`, rate limited in `advance`."""
    for j in range(4):
        dx[SPOOL + j] = x[SPOOL_D + j]
        dx[SPOOL_D + j] = sc[WN] * sc[WN] * (u[j] - x[SPOOL + j]) - 2.0 * sc[ZETA_V] * sc[WN] * x[SPOOL_D + j]


# -- the whole plant -------------------------------------------------------------------------------------------------

@_kernel
def derivatives(x, sc, geo, hyd, flow, lim, u, dx, aux, work):
    """The state's rates into `dx` (cleared by the caller) and the auxiliary outputs into `aux`; `work`
    (N_WORK × 4) is scratch that carries the cylinders' lengths from one step to the next."""
    p_pump, q_in_total = _valves(x, sc, hyd, flow, aux, work)
    arm = _arm(x, sc)
    mass = _mass_matrix(sc, x[EXT], x[BETA])
    f_x, f_y = _rope(x, sc, arm, dx)
    tau_a = _boom_cylinder(x, sc, geo, hyd, lim, work, 1, sc[K_SHOULDER], mass[0], dx, aux)
    tau_b = _boom_cylinder(x, sc, geo, hyd, lim, work, 2, 3.0 * sc[EI_EXT] / x[EXT], mass[2], dx, aux)
    _links(x, sc, arm, mass, tau_a, tau_b, f_x, f_y, dx)
    _extension(x, sc, hyd, lim, work, arm, f_x, f_y, dx)
    _slew(x, sc, geo, hyd, lim, work, arm, dx)
    _spools(x, sc, u, dx)
    dx[E_PUMP] = p_pump * (q_in_total if sc[SUPPLY_P] > 0.0 else sc[Q_PUMP])
    dx[E_LOAD_SENSING] = p_pump * q_in_total


@njit(cache=True)
def advance(x, sc, geo, hyd, flow, lim, u, dt, steps, aux):
    """Integrate `steps` fixed steps of `dt` in place (semi-implicit Euler: rates first, then positions)."""
    dx = np.zeros(N_STATE)
    work = np.zeros((N_WORK, 4))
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
