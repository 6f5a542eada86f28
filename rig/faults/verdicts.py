"""Judging a run: its metrics against the scenario's `[bounds]`, and its expectations against what the
observer saw, one verdict per check.

Each check is timed from its fault's start (`after`) or the run's start, and
must hold within `within_s` (or by the run's end):

- `controller_mode`, `valve_state`, `dm1_spn`: the first time the controller's
  mode, the valve's mode or a DM1's SPN is the one expected (measured: the
  latency, s);
- `motion_stops`: from some time on, to the fault's end (or the run's), the
  tool centre moves less than STOP_SPEED_M_S averaged over STOP_WINDOW_S (so a
  held load that still rings is stopped, one that creeps or falls is not);
  measured: when it stopped (s);
- `tool_excursion_max_m`: the farthest the tool centre gets from where it was
  at the fault's start (m), at most the value (for a fault at rest);
- `tool_excursion_min_m`: the same distance at least the value: proof that
  the fault moved the crane (a load that falls off springs the boom back);
- `path_deviation_max_m`: the farthest the true tool centre gets from the
  planned path (the polyline of the legs) after the fault's start (m), at most
  the value (for a fault during motion, where the excursion would count the
  motion the operator asked for);
- `recovers`: after the fault ends, the controller is heard again with its
  fault flags clear and no valve reports fail-safe or fault, and so to the
  run's end (measured: how long after the fault's end, s).

Observations without the truth (a real crane's log) leave the checks on the
tool centre (`NEEDS_TRUTH`) not judged: not passed, never failed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from cranehil.dbc.vocabulary import ControllerMode, ValveMode
from cranehil.rig.operator.path_metrics import distance_to_polyline

from .observer import Observations
from .spec import DISTANCES, EPS, Expectation, Fault

STOP_SPEED_M_S = 0.01
STOP_WINDOW_S = 0.5
HEALTHY_VALVE = (ValveMode.Init, ValveMode.Operational)
NEEDS_TRUTH = ("motion_stops", *DISTANCES)   # measured on the true tool centre, which only the rig knows


@dataclass(frozen=True)
class Verdict:
    index: int        # of the [[expect]] table
    check: str
    expectation: str
    measured: float   # NaN: never happened
    limit: float      # inf: by the run's end
    unit: str
    passed: bool
    judged: bool = True   # False: the check needs what was not observed (the truth of a real crane's log)
    note: str = ""        # what was seen instead, when the check never happened (the SPNs a DM1 carried)

    def as_dict(self) -> dict:
        return {"index": self.index, "check": self.check, "expectation": self.expectation,
                "measured": self.measured, "limit": self.limit, "unit": self.unit, "passed": self.passed,
                "judged": self.judged, "note": self.note}


def bound_verdicts(bounds: dict[str, float], metrics: dict[str, float]) -> dict[str, bool]:
    """Each `[bounds]` key: whether the run's metric of that name is at most its bound (a metric the run did not
    measure, or NaN, fails)."""
    return {key: bool(metrics.get(key, math.inf) <= bound) for key, bound in bounds.items()}


def judge(expectations: tuple[Expectation, ...], faults: tuple[Fault, ...], seen: Observations,
          path: list[tuple[float, float]]) -> list[Verdict]:
    """A verdict per expectation; `path` is the planned path's polyline (m), for `path_deviation_max_m`."""
    return [_judge(e, faults, seen, path) for e in expectations]


def _verdict(e: Expectation, measured: float, limit: float, unit: str, passed: bool) -> Verdict:
    return Verdict(e.index, e.check, e.describe(), measured, limit, unit, bool(passed))


def _judge(e: Expectation, faults: tuple[Fault, ...], seen: Observations, path: list[tuple[float, float]]) -> Verdict:
    t = np.asarray(seen.times)
    fault = faults[e.after] if e.after is not None else None
    t0 = fault.at_s if fault is not None else 0.0
    limit = e.within_s if e.within_s is not None else math.inf
    if not seen.truth and e.check in NEEDS_TRUTH:
        return Verdict(e.index, e.check, e.describe(), math.nan, float(e.value) if e.check in DISTANCES else limit,
                       "m" if e.check in DISTANCES else "s", False, judged=False)
    if len(t) == 0:
        return _verdict(e, math.nan, float(e.value) if e.check in DISTANCES else limit, "", False)
    if e.check in DISTANCES:
        return _distance(e, t, t0, limit, seen, path)
    if e.check == "motion_stops":
        return _stops(e, t, t0, fault.end_s if fault is not None else math.inf, limit, seen)
    if e.check == "recovers":
        return _recovers(e, t, fault, limit, seen)
    if e.check == "dm1_spn":
        verdict = _first(e, [d[0] for d in seen.dm1 if d[2] == e.value and d[0] >= t0 - EPS], t0, limit)
        return verdict if not math.isnan(verdict.measured) else replace(verdict, note=_dm1_seen(seen, t0))
    if e.check == "controller_mode":
        hits = [m == ControllerMode[e.value] for m in seen.controller_mode]
    elif e.check == "valve_state":
        hits = [m == ValveMode[e.value] for m in seen.valve_modes[e.target]]
    else:
        raise ValueError(f"no verdict for the check {e.check!r}")
    return _first(e, [float(x) for x, hit in zip(t, hits, strict=True) if hit and x >= t0 - EPS], t0, limit)


def _dm1_seen(seen: Observations, t0: float) -> str:
    """The SPN/FMI pairs DM1 carried from `t0` on, and from which source addresses."""
    pairs = sorted({(spn, fmi, source) for t, source, spn, fmi in seen.dm1 if t >= t0 - EPS},
                   key=lambda p: (p[0], p[1], -1 if p[2] is None else p[2]))
    if not pairs:
        return "no DM1 carried a DTC from then on"
    return "DM1 carried instead: " + ", ".join(
        f"SPN {spn} FMI {fmi}" + ("" if source is None else f" from 0x{source:02X}") for spn, fmi, source in pairs)


def _first(e: Expectation, times: list[float], t0: float, limit: float) -> Verdict:
    latency = times[0] - t0 if times else math.nan
    return _verdict(e, latency, limit, "s", bool(times) and latency <= limit + EPS)


def _distance(e: Expectation, t: np.ndarray, t0: float, limit: float, seen: Observations,
              path: list[tuple[float, float]]) -> Verdict:
    """The largest distance (m) in the window from t0: to the planned path, or to where the tool was at t0."""
    tool = np.asarray(seen.tool)
    window = (t >= t0 - EPS) & (t <= t0 + limit + EPS)
    if not window.any():
        return _verdict(e, math.nan, float(e.value), "m", False)
    if e.check == "path_deviation_max_m":
        worst = max(distance_to_polyline(x, y, path) for x, y in tool[window])
    else:
        worst = float(np.max(np.hypot(*(tool[window] - tool[np.argmax(window)]).T)))
    ok = worst >= float(e.value) if e.check == "tool_excursion_min_m" else worst <= float(e.value)
    return _verdict(e, float(worst), float(e.value), "m", ok)


def _stops(e: Expectation, t: np.ndarray, t0: float, end: float, limit: float, seen: Observations) -> Verdict:
    tool = np.asarray(seen.tool)
    lag = max(1, round(STOP_WINDOW_S / (t[1] - t[0]))) if len(t) > 1 else 1
    speed = np.full(len(t), math.inf)
    speed[lag:] = np.hypot(*(tool[lag:] - tool[:-lag]).T) / (t[lag:] - t[:-lag])
    idx = np.flatnonzero((t >= t0 - EPS) & (t < end - EPS))
    moving = idx[speed[idx] >= STOP_SPEED_M_S]
    if len(idx) == 0 or (len(moving) and moving[-1] == idx[-1]):
        return _verdict(e, math.nan, limit, "s", False)
    stopped_from = float(t[moving[-1] + 1]) - STOP_WINDOW_S if len(moving) else t0
    latency = max(stopped_from - t0, 0.0)
    return _verdict(e, latency, limit, "s", latency <= limit + EPS)


def _recovers(e: Expectation, t: np.ndarray, fault: Fault | None, limit: float, seen: Observations) -> Verdict:
    if fault is None or not math.isfinite(fault.end_s):   # nothing ends: nothing to recover from
        return _verdict(e, math.nan, limit, "s", False)
    healthy = np.array([f is False and all(m[i] in HEALTHY_VALVE for m in seen.valve_modes.values())
                        for i, f in enumerate(seen.controller_faulted)])
    after = np.flatnonzero(t >= fault.end_s - EPS)
    if len(after) == 0 or not healthy[after[-1]]:
        return _verdict(e, math.nan, limit, "s", False)
    sick = after[~healthy[after]]
    since = float(t[sick[-1] + 1]) if len(sick) else float(t[after[0]])
    return _first(e, [since], fault.end_s, limit)
