"""The parts of a log a fit can use: steady lever holds and rests after a release, found from the bus alone.

A hold is a stretch where the controller's command to a valve (AuxValveCommand: flow % and direction) stays
the same for at least `MIN_HOLD_S`; its first `SETTLE_S` or `SETTLE_SHARE` of it, whichever is longer (the lever
ramp, the valve's delay and spool, the oil's compression up to what friction needs) are not steady and are
left out. A rest is a stretch where no valve is commanded any
flow; it starts with the ringing of the release before it (`ringing` has it whole), its statics are taken
after `RING_S`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bus_log import BusLog

MIN_HOLD_S = 0.4
SETTLE_S = 0.35
SETTLE_SHARE = 0.4   # of a longer hold: a slow level takes longer to build the pressure its friction needs
MIN_REST_S = 2.0
RING_S = 2.0   # after a release the ringing has decayed to within the sensors' noise (ζ ≥ 0.02 at ≥ 0.6 Hz: e⁻²)


@dataclass(frozen=True)
class Span:
    start_s: float
    end_s: float

    def mask(self, t: np.ndarray) -> np.ndarray:
        return (t >= self.start_s) & (t <= self.end_s)


def _runs(t: np.ndarray, key: np.ndarray, min_s: float) -> list[tuple[float, float, int]]:
    """(start, end, index of the first sample) of the runs of equal `key` lasting at least `min_s`."""
    if not len(t):
        return []
    edges = np.flatnonzero(np.diff(key) != 0) + 1
    starts, ends = np.r_[0, edges], np.r_[edges, len(t)] - 1
    return [(float(t[a]), float(t[b]), int(a)) for a, b in zip(starts, ends, strict=True) if t[b] - t[a] >= min_s]


def command_key(log: BusLog, valve: int) -> tuple[np.ndarray, np.ndarray]:
    """The valve's command over time as one integer per frame: direction state and flow in 0.01 %."""
    s = log.series.get(f"AuxValveCommand_{valve}")
    if s is None:
        return np.zeros(0), np.zeros(0, np.int64)
    flow = np.where(np.isfinite(s["PortFlowCommandExt"]), s["PortFlowCommandExt"], s["PortFlowCommand"])
    return s["t"], s["ValveState"].astype(np.int64) * 100_000 + np.round(flow * 100).astype(np.int64)


def holds(log: BusLog, valve: int) -> list[Span]:
    """The steady part of every hold of one valve's command with flow asked for."""
    t, key = command_key(log, valve)
    return [Span(a + max(SETTLE_S, SETTLE_SHARE * (b - a)), b) for a, b, i in _runs(t, key, MIN_HOLD_S + SETTLE_S)
            if key[i] % 100_000 > 0]


def holds_alone(log: BusLog, valve: int, others: list[int]) -> list[Span]:
    """The valve's holds during which none of `others` was commanded any flow (the pump was not shared)."""
    keys = [command_key(log, v) for v in others]
    return [span for span in holds(log, valve)
            if not any(np.any(key[span.mask(t)] % 100_000 > 0) for t, key in keys)]


def rests(log: BusLog, valves: list[int]) -> list[Span]:
    """Every stretch with all `valves` commanded no flow, from its start (the release)."""
    keys = [command_key(log, v) for v in valves]
    if not keys or not len(keys[0][0]):
        return []
    t = keys[0][0]
    idle = np.ones(len(t), bool)
    for tv, key in keys:
        idle &= np.interp(t, tv, (key % 100_000 == 0).astype(float)) > 0.5 if len(tv) else False
    return [Span(a, b) for a, b, i in _runs(t, idle.astype(np.int64), MIN_REST_S) if idle[i]]


def window_mean(t: np.ndarray, v: np.ndarray, span: Span) -> float:
    m = span.mask(t)
    return float(np.mean(v[m])) if m.any() else float("nan")


def window_slope(t: np.ndarray, v: np.ndarray, span: Span) -> tuple[float, float]:
    """Least-squares slope (per s) of the samples in `span`, and its standard error; NaN with too few."""
    m = span.mask(t)
    if m.sum() < 5:
        return float("nan"), float("nan")
    tt, vv = t[m] - t[m].mean(), v[m]
    slope = float(np.dot(tt, vv - vv.mean()) / np.dot(tt, tt))
    resid = vv - vv.mean() - slope * tt
    return slope, float(np.sqrt(np.sum(resid ** 2) / (len(tt) - 2) / np.dot(tt, tt)))
