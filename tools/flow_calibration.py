"""The thesis's flow-characteristic calibration made automatic (Münzer §3.3.1), as a node on the machine bus.

Steps, run as a script over simulated or wall-clock time:

1. unlock the valve's service access (seed and key) and read its ten constants;
2. set a linear characteristic without dead-band (not committed), so that an
   Auxiliary Valve Command of p % puts the spool at p % of its stroke;
3. sweep the spool up and then down in both directions, holding each
   position until the motion is steady and measuring the flow from the joint's
   sensor (position slope × geometry term × cylinder area); each hold goes the
   way that brings the joint back towards its start, so the sweep stays put;
4. fit the dead-band and the cubic per direction (`flow_fit`), write the ten
   constants and commit them;
5. verify: command flows through the new characteristic and compare the
   measured flows.

It refuses to start with the joint within `margin` of its end stops and stops
the valve (blocked command, the original constants set back) when the joint
nears them, when the valve stops answering, or when the tool is interrupted.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from cranehil.dbc.codec import Codec, Decoded
from cranehil.dbc.vocabulary import JOINT_SENSORS, FailSafeMode, ParamStatus, UnlockResult, ValveState
from cranehil.firmware_sim.parameters import FLOW_KEYS
from cranehil.model.crane import JointSpec
from cranehil.model.flow_characteristic import DirectionCurve, FlowCharacteristic

from .flow_fit import DirectionFit, deadband_hysteresis, fit_direction, measured_flow
from .service_client import ServiceClient

SWEEP = (*np.round(np.arange(0.05, 0.36, 0.03), 3), 0.45, 0.55, 0.65, 0.75, 0.85, 1.0)
VERIFY_PCT = (30.0, 60.0, 90.0)


class CalibrationError(RuntimeError):
    pass


@dataclass
class CalibrationReport:
    extend: DirectionFit | None = None
    retract: DirectionFit | None = None
    hysteresis_extend: float = 0.0
    hysteresis_retract: float = 0.0
    verify_errors: list[tuple[float, float]] = field(default_factory=list)   # (commanded %, error / rated)
    committed: bool = False

    @property
    def characteristic(self) -> FlowCharacteristic:
        return FlowCharacteristic(self.extend.curve, self.retract.curve)


class FlowCalibration(ServiceClient):
    def __init__(self, codecs: dict[str, Codec], joint: JointSpec, *, settle_s: float = 1.0, measure_s: float = 2.0,
                 margin: float = 0.1, write: bool = True):
        super().__init__(codecs, joint.valve_number, timeout_s=1.0)
        self.joint = joint
        self.settle_s, self.measure_s, self.margin, self.write = settle_s, measure_s, margin, write
        self.report = CalibrationReport()
        self.error: CalibrationError | None = None
        self.done = False
        self._command = (0.0, ValveState.Blocked)
        self._position: float | None = None
        self._samples: list[tuple[float, float]] | None = None
        self._original: dict[str, float] = {}
        self._script: Iterator[float | None] = self._run()
        self._wake = 0.0
        self._measured = 0.0
        self._session = False   # the valve has granted this tool's unlock: it takes the tool's commands
        self.subscribe("machine", JOINT_SENSORS[joint.name], handler=self._on_sensor)
        self.every("machine", f"AuxValveCommand_{joint.valve_number}", self._avc)

    # -- bus ------------------------------------------------------------------------

    def _on_sensor(self, decoded: Decoded, now: float) -> None:
        self._position = decoded.values[JOINT_SENSORS[self.joint.name]]
        if self._samples is not None:
            self._samples.append((now, self._position))

    def _avc(self, now: float) -> dict[str, float] | None:
        """The valve command; none before the valve has unlocked this tool's session (it would be a foreign
        sender's command to the valve, and ignored as one)."""
        if not self._session:
            self._session = any(r.op == "unlock" and r.status == UnlockResult.Granted.name for r in self.results)
            if not self._session:
                return None
        pct, state = self._command   # the coarse and the fine port flow: the codec rounds each
        return {"PortFlowCommand": pct, "ValveState": state, "FailSafeMode": FailSafeMode.Block,
                "PortFlowCommandExt": pct}

    def step(self, now: float) -> None:
        super().step(now)
        if self.done or now < self._wake:
            return
        try:
            self._check_safe()
            wait = next(self._script)
        except StopIteration:
            self._finish_run()
            return
        except CalibrationError as exc:
            self.abort(str(exc))
            return
        self._wake = now + (wait or 0.0)

    def abort(self, why: str) -> None:
        """Stop the valve and set the original constants back (not committed)."""
        self._command = (0.0, ValveState.Blocked)
        self._samples = None
        self.queue.clear()
        for name, value in self._original.items():
            self.set(name, value)
        self.error = CalibrationError(f"calibration of the {self.joint.name} valve stopped: {why}")
        self.done = True

    def _finish_run(self) -> None:
        self._command = (0.0, ValveState.Blocked)
        self.done = True

    def _check_safe(self) -> None:
        if self._position is None:
            return
        span = self.joint.maximum - self.joint.minimum
        if not self.joint.minimum + self.margin * span <= self._position <= self.joint.maximum - self.margin * span:
            raise CalibrationError(f"the {self.joint.name} is at {self._position:.3f}, within "
                                   f"{100 * self.margin:.0f} % of its end stops")

    # -- the procedure --------------------------------------------------------------

    def _await_service(self) -> Iterator[None]:
        while not self.idle:
            yield None
        bad = [r for r in self.results if r.status not in (ParamStatus.Ok.name, UnlockResult.Granted.name)]
        if bad:
            raise CalibrationError(f"the valve refused {bad[0].op} {bad[0].name or ''}: {bad[0].status}")

    def _hold(self, spool: float) -> Iterator[float]:
        pct = abs(spool) * 100.0
        self._command = (pct, ValveState.Extend if spool > 0 else ValveState.Retract)
        yield self.settle_s
        self._samples = []
        yield self.measure_s
        samples, self._samples = np.array(self._samples), None
        self._command = (0.0, ValveState.Blocked)
        if len(samples) < 5:
            raise CalibrationError(f"no {JOINT_SENSORS[self.joint.name]} from the sensor during a hold")
        self._measured = measured_flow(self.joint, samples[:, 0], samples[:, 1])
        yield 0.1

    def _run(self) -> Iterator[float | None]:
        while self._position is None:
            yield None
        start = self._position
        self._check_safe()
        self.unlock()
        for name in FLOW_KEYS:
            self.get(name)
        yield from self._await_service()
        self._original = {r.name: r.value for r in self.results if r.op == "get"}
        rated = self.joint.rated_flow_m3s
        line = DirectionCurve(0.0, (0.0, rated, 0.0, 0.0))   # no dead-band: p % of command is p % of stroke
        for name, value in zip(FLOW_KEYS, FlowCharacteristic(line, line).constants(), strict=True):
            self.set(name, value)
        yield from self._await_service()
        points = {1: [], -1: []}
        for magnitude in (*SWEEP, *reversed(SWEEP)):
            # first the direction that brings the joint back towards where it started
            order = (1, -1) if self._position <= start else (-1, 1)
            if self.joint.geometry.gain(self._position) < 0:
                order = order[::-1]
            for sign in order:
                yield from self._hold(sign * magnitude)
                points[sign].append((magnitude, self._measured))
        for sign, attr in ((1, "extend"), (-1, "retract")):
            data = np.array(points[sign])
            setattr(self.report, attr, fit_direction(data[:, 0], data[:, 1], rated))
            setattr(self.report, f"hysteresis_{attr}", deadband_hysteresis(data[:, 0], data[:, 1], rated))
        if not self.write:
            for name, value in self._original.items():
                self.set(name, value)
            yield from self._await_service()
            return
        for name, value in zip(FLOW_KEYS, self.report.characteristic.constants(), strict=True):
            self.set(name, value)
        self.commit()
        yield from self._await_service()
        self.report.committed = True
        for pct in VERIFY_PCT:
            for sign in (1, -1):
                yield from self._hold(sign * pct / 100.0)
                self.report.verify_errors.append((sign * pct, (abs(self._measured) - pct / 100 * rated) / rated))
