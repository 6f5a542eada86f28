"""The pump's flow limit, from holds where the valves together asked for more than it delivers.

With several sections open at once the valves' fitted curves say what they would pass (at their measured
spool positions); when that exceeds what the joints' speeds show passed by more than `SATURATED`, the pump
was the limit and the flow that passed is its delivery. The mean over such holds is the estimate; with none
the pump is not identified (its limit was never reached).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cranehil.dbc.vocabulary import JOINT_SENSORS
from cranehil.model.crane import CraneSpec
from cranehil.tools.flow_fit import measured_flow

from .bus_log import BusLog
from .estimate import Estimate
from .holds import Span, holds, window_mean

SATURATED = 1.1
MIN_SAMPLES = 10

Curve = Callable[[str, float], float]   # (joint, signed spool) → signed flow (m³/s) the fitted valve passes


def fit_pump(log: BusLog, crane: CraneSpec, curve: Curve) -> Estimate:
    sheet = crane.pump_flow_m3s
    passed = []
    for span in _shared_holds(log, crane):
        demand, flow = 0.0, 0.0
        for joint, spec in crane.joints.items():
            sensor = JOINT_SENSORS[joint]
            t, q = log.signal(sensor, sensor)
            m = span.mask(t)
            spool = window_mean(*log.signal(f"ValveStatus_{spec.valve_number}", "SpoolPosition"), span)
            if m.sum() < MIN_SAMPLES or not np.isfinite(spool):
                break
            demand += abs(curve(joint, spool))
            flow += abs(measured_flow(spec, t[m], q[m]))
        else:
            if flow > 0 and demand > SATURATED * flow:
                passed.append(flow)
    if not passed:
        return Estimate.not_identified(sheet, "m3/s", "the valves never asked for more than the pump delivered")
    return Estimate(float(np.mean(passed)), float(np.std(passed) / np.sqrt(len(passed))) if len(passed) > 1
                    else float("nan"), True, "m3/s", f"{len(passed)} flow-limited holds")


def _shared_holds(log: BusLog, crane: CraneSpec) -> list[Span]:
    """Holds of one valve during which at least one other valve held a command too."""
    spans = {j: holds(log, s.valve_number) for j, s in crane.joints.items()}
    out = []
    for joint, mine in spans.items():
        others = [s for j, ss in spans.items() if j != joint for s in ss]
        for span in mine:
            overlap = [Span(max(span.start_s, o.start_s), min(span.end_s, o.end_s)) for o in others
                       if o.start_s < span.end_s and o.end_s > span.start_s]
            out += [o for o in overlap if o.end_s - o.start_s > 0.3]
    return sorted(set(out), key=lambda span: span.start_s)   # each shared stretch once, not once per valve
