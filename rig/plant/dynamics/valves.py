"""The valves' kernels: each section's chamber flows (a compensated PVG section or an uncompensated 4/3
orifice valve), with regeneration and the holding valves' lowering path (m³/s, Pa).
"""

from __future__ import annotations

import math

from .compiled import kernel
from .elements import compensated, cushion, holding_valve_opening, nominal_flow, orifice, series_gain, supply_pressure
from .layout import (
    AUX_FLOW0,
    AUX_PUMP_DELIVERED,
    AUX_PUMP_PRESSURE,
    DP_COMP,
    DP_MO,
    FLOW_ORIFICE_GAIN,
    FLOW_ORIFICE_VALVE,
    FLOW_RATED,
    HYD_ANNULUS_AREA,
    HYD_OC_GAIN,
    HYD_OVERCENTRE,
    HYD_PISTON_AREA,
    HYD_REGENERATIVE,
    P_TANK,
    PRESSURE,
    SPOOL,
    WORK_ACTIVE,
    WORK_K_OUT_A,
    WORK_K_OUT_B,
    WORK_LENGTH,
    WORK_P_IN,
    WORK_Q_NOM,
    WORK_QA,
    WORK_QB,
)


@kernel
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


@kernel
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


@kernel
def _regeneration_gain(sc, hyd, flow, work, j, s, pa, pb):
    """Orifice gain (m³/s/√Pa) from the rod side back to chamber A when extending: through the rod-side
    holding valve of a two-direction pair (piloted from A), or straight through the spool."""
    if hyd[j, HYD_OVERCENTRE] > 0.5:
        k = holding_valve_opening(sc, pb, pa) * hyd[j, HYD_OC_GAIN]
    else:
        k = flow[j, FLOW_RATED] / math.sqrt(sc[DP_MO])
    return k * cushion(sc, hyd, j, s, work[WORK_LENGTH, j])


@kernel
def _lowering_gain(sc, hyd, j, k, pa, pb):
    """Meter-out gain (m³/s/√Pa) out of chamber A when retracting: the spool's `k`, in series with the
    over-centre valve where there is one (opened by pa plus the pilot ratio times pb)."""
    if hyd[j, HYD_OVERCENTRE] > 0.5:
        return series_gain(k, holding_valve_opening(sc, pa, pb) * hyd[j, HYD_OC_GAIN])
    return k


@kernel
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


@kernel
def valve_flows(x, sc, hyd, flow, aux, work):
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
