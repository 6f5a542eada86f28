"""Supervision of what the controller relies on: sensors fresh and plausible, valves healthy.

A sensor is implausible when its reading lies outside the joint's range by
more than a margin, or jumps between two samples faster than the joint can
move, or when it and the valve's analog input of the same joint disagree for
longer than a moment (a stuck, drifting or offset sensor: `Agreement`). A
cylinder's hose has burst when the pressure at the valve's port and at the
cylinder differ by far more than the hose's flow loss, for a moment (the
holding valve keeps the cylinder's side up). A valve is faulted when its status reports the fault or fail-safe mode,
a spool-monitor, sensor or command time-out fault, or when its status has gone
stale (the valve is lost). Plain state over decoded values; the node feeds it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from cranehil.dbc.vocabulary import ValveMode

VALVE_FAULT_SIGNALS = ("FaultSpoolMonitor", "FaultSensor", "FaultCommandTimeout")


@dataclass
class SensorPlausibility:
    """Range and rate check of one joint sensor (rad or m)."""

    minimum: float
    maximum: float
    margin: float
    max_rate: float           # rad/s or m/s: faster than any valve can drive the joint
    _last: tuple[float, float] | None = field(default=None, repr=False)

    def check(self, value: float, sample_time_s: float) -> bool:
        """True when `value`, received at `sample_time_s`, is plausible."""
        ok = self.minimum - self.margin <= value <= self.maximum + self.margin
        if self._last is not None and sample_time_s > self._last[1]:
            rate = abs(value - self._last[0]) / (sample_time_s - self._last[1])
            ok = ok and rate <= self.max_rate
        if sample_time_s != (self._last or (None, None))[1]:
            self._last = (value, sample_time_s)
        return ok


@dataclass
class Agreement:
    """Two measurements of one quantity that must agree: a difference above `tolerance` that lasts longer than
    `time_s` (s) latches a disagreement until they agree again."""

    tolerance: float
    time_s: float
    _since: float | None = field(default=None, repr=False)
    failed: bool = False

    def check(self, a: float, b: float, now: float) -> bool:
        """True while `a` and `b` agree (or disagree only for a moment)."""
        if abs(a - b) <= self.tolerance:
            self._since, self.failed = None, False
        elif self._since is None:
            self._since = now
        elif now - self._since > self.time_s + 1e-9:
            self.failed = True
        return not self.failed


def valve_faulted(status: dict[str, float]) -> bool:
    """True when a valve's status message reports a fault that must stop the crane."""
    return int(status["Mode"]) in (ValveMode.FailSafe, ValveMode.Fault) or any(
        int(status[s]) for s in VALVE_FAULT_SIGNALS)
