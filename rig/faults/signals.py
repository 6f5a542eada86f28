"""Sensor and analog-wire faults on the values the plant sends, before they are encoded.

The plant emulates the CAN sensors and the wires to the valves' analog
inputs; these faults change what they report, as a failing sensor would:
`sensor_stuck` (the reading at the fault's start, or `value`), `sensor_offset`
(+ `value`), `sensor_drift` (+ `rate_per_s` per second since the start),
`sensor_noise` (+ seeded normal noise of `std`), `wire_break` (the analog input
reads its open-circuit `volts`) and `sensor_silent` (the CAN sensor sends
nothing). Values are in the signal's SI unit and clamped to its DBC range.
"""

from __future__ import annotations

import math

import numpy as np

from cranehil.dbc.codec import Codec
from cranehil.dbc.vocabulary import signal_range

from .spec import Fault

SIGNAL_KINDS = ("sensor_stuck", "sensor_offset", "sensor_drift", "sensor_noise", "wire_break", "sensor_silent")
SEED_STREAM = 0x5E45


class SignalFaults:
    def __init__(self, faults: list[Fault], codecs: dict[str, Codec], seed: int):
        self.by_message: dict[str, list[Fault]] = {}
        for fault in faults:
            if fault.kind in SIGNAL_KINDS:
                self.by_message.setdefault(fault.target.partition(".")[0], []).append(fault)
        self._codecs = codecs
        self._rng = np.random.default_rng([seed, SEED_STREAM])
        self._stuck: dict[int, float] = {}

    def __bool__(self) -> bool:
        return bool(self.by_message)

    def apply(self, bus: str, message: str, values: dict[str, float], now: float) -> dict[str, float] | None:
        """The values as the faulty sensor sends them; None when it sends nothing (the `Node.value_filter`)."""
        faults = self.by_message.get(message)
        if not faults:
            return values
        out = values
        for fault in faults:
            if not fault.active(now):
                continue
            if fault.kind == "sensor_silent":
                return None
            signal = fault.target.partition(".")[2]
            out = dict(out) if out is values else out
            lo, hi = signal_range(self._codecs[bus], message, signal)
            out[signal] = min(max(self._value(fault, out[signal], now), lo), hi)
        return out

    def _value(self, fault: Fault, value: float, now: float) -> float:
        p = fault.params
        if fault.kind == "sensor_stuck":
            if fault.index not in self._stuck:
                self._stuck[fault.index] = value if math.isnan(p["value"]) else p["value"]
            return self._stuck[fault.index]
        if fault.kind == "sensor_offset":
            return value + p["value"]
        if fault.kind == "sensor_drift":
            return value + p["rate_per_s"] * (now - fault.at_s)
        if fault.kind == "sensor_noise":
            return value + float(self._rng.normal(0.0, p["std"]))
        if fault.kind == "wire_break":
            return p["volts"]
        raise ValueError(f"{fault.kind} is no signal fault")
