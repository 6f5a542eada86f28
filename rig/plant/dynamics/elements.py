"""The plant's geometry and valve elements: cylinder length and lever arm, flow characteristic, orifices,
end cushions, holding valves, pressure compensators and the supply (numba kernels, SI units).
"""

from __future__ import annotations

import math

from cranehil.model.cylinder import QUADRANGLE_STEP_RAD

from .compiled import kernel, quadrangle_length_kernel
from .layout import (
    CUSHION_L,
    CUSHION_MIN,
    DP_COMP,
    FLOW_CURVE_EXT,
    FLOW_CURVE_RET,
    FLOW_DEADBAND_EXT,
    FLOW_DEADBAND_RET,
    GEO_GEAR,
    GEO_KIND,
    GEO_OFFSET,
    GEO_PIVOT_A,
    GEO_PIVOT_B,
    GEO_QUADRANGLE,
    GEO_SIGN,
    HYD_LENGTH_MAX,
    HYD_LENGTH_MIN,
    KIND_PIVOT,
    KIND_QUADRANGLE,
    KIND_ROTARY,
    MARGIN,
    OC_CRACK,
    OC_PILOT,
    OC_SPAN,
    P_TANK,
    Q_PUMP,
    RELIEF,
    SUPPLY_P,
    WORK_ACTIVE,
    WORK_P_IN,
    WORK_Q_NOM,
)

LAMINAR_PA = 1e5      # orifices turn laminar below 1 bar drop


@kernel
def _quadrangle(g, theta):
    """Cylinder length (m) of a quadrangle drive, its geometry row `g`, at joint angle `theta` (rad)."""
    q = GEO_QUADRANGLE
    return quadrangle_length_kernel(theta, g[q], g[q + 1], g[q + 2], g[q + 3], g[q + 4], g[q + 5], g[q + 6],
                                    g[q + 7], g[q + 8], g[q + 9])


@kernel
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


@kernel
def _opened_flow(flow, j, travel, deadband, curve):
    """Unsigned flow (m³/s) of one direction of the flow characteristic (columns `deadband`, `curve`) at spool
    travel `travel` (fraction, ≥ 0)."""
    db = flow[j, deadband]
    if travel <= db:
        return 0.0
    x = min((travel - db) / (1.0 - db), 1.0)
    return max(flow[j, curve] + x * (flow[j, curve + 1] + x * (flow[j, curve + 2] + x * flow[j, curve + 3])), 0.0)


@kernel
def nominal_flow(flow, j, s):
    """Signed flow (m³/s, + extend) of the flow-control spool at position s."""
    if s >= 0.0:
        return _opened_flow(flow, j, s, FLOW_DEADBAND_EXT, FLOW_CURVE_EXT)
    return -_opened_flow(flow, j, -s, FLOW_DEADBAND_RET, FLOW_CURVE_RET)


@kernel
def orifice(k, dp):
    """Turbulent orifice flow k·√Δp, linear below LAMINAR_PA so the flow is smooth through zero."""
    if dp >= LAMINAR_PA:
        return k * math.sqrt(dp)
    if dp <= -LAMINAR_PA:
        return -k * math.sqrt(-dp)
    return k * dp / math.sqrt(LAMINAR_PA)


@kernel
def series_gain(k1, k2):
    """Two orifices (gains m³/s/√Pa) in series: one gain; 0 if either is shut."""
    if k1 <= 0.0 or k2 <= 0.0:
        return 0.0
    return 1.0 / math.sqrt(1.0 / (k1 * k1) + 1.0 / (k2 * k2))


@kernel
def cushion(sc, hyd, j, s, length):
    """End cushion: the outlet's opening shrinks to CUSHION_MIN over the last CUSHION_L of the stroke the
    piston moves towards (1 elsewhere, for the slew motor, and before the first step has set `length`)."""
    if j == 0 or sc[CUSHION_L] <= 0.0 or length <= 0.0:
        return 1.0
    left = hyd[j, HYD_LENGTH_MAX] - length if s > 0.0 else length - hyd[j, HYD_LENGTH_MIN]
    return sc[CUSHION_MIN] + (1.0 - sc[CUSHION_MIN]) * min(max(left / sc[CUSHION_L], 0.0), 1.0)


@kernel
def holding_valve_opening(sc, p_load, p_pilot):
    """Opening (0..1) of an over-centre valve: its own load pressure plus the pilot ratio times the pilot's (Pa)."""
    return min(max((p_load + sc[OC_PILOT] * p_pilot - sc[OC_CRACK]) / sc[OC_SPAN], 0.0), 1.0)


@kernel
def compensated(q_nom, p_supply, p_port, dp_comp):
    """Meter-in flow (m³/s) of a compensated section: `q_nom` while the supply is `dp_comp` (Pa) or more above the
    port's pressure, less below that."""
    if p_supply <= p_port:
        return 0.0
    return q_nom * min(1.0, math.sqrt((p_supply - p_port) / dp_comp))


@kernel
def _supply_drawn(sc, work, p_supply):
    """The flow (m³/s) the compensated sections in `work` draw at supply pressure `p_supply` (Pa)."""
    total = 0.0
    for j in range(4):
        if work[WORK_ACTIVE, j] > 0.5:
            total += compensated(work[WORK_Q_NOM, j], p_supply, work[WORK_P_IN, j], sc[DP_COMP])
    return total


@kernel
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
