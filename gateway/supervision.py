"""Supervision of what the controller relies on: sensors fresh and plausible, valves healthy.

A sensor is implausible when its reading lies outside the joint's range by
more than a margin, or jumps between two samples faster than the joint can
move. A valve is faulted when its status reports the fault or fail-safe mode,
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


def valve_faulted(status: dict[str, float]) -> bool:
    """True when a valve's status message reports a fault that must stop the crane."""
    return int(status["Mode"]) in (ValveMode.FailSafe, ValveMode.Fault) or any(
        int(status[s]) for s in VALVE_FAULT_SIGNALS)
