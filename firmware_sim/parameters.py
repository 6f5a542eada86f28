"""The valve's parameter set: the registers behind get / set / commit.

Which parameters exist, their identifiers and their ranges come from the DBC
(the multiplexed signals of `ParamRequest_n`), so the protocol stays the only
contract. Values are in SI units: the ten flow-characteristic constants
(dead-bands as spool fractions, coefficients in m³/s), the damping gains and
time constants per direction, the joint-velocity program's gains, the command
time-out, the fail-safe state, the active program and the spool-monitor
limits. `validate` checks what a single range cannot: the flow curve must
rise over the stroke.
"""

from __future__ import annotations

from dataclasses import dataclass

from cranehil.dbc.codec import Codec
from cranehil.dbc.vocabulary import FailSafeMode, ParamStatus, ValveProgram
from cranehil.model.crane import JointSpec
from cranehil.model.flow_characteristic import FlowCharacteristic

FLOW_KEYS = ("DeadbandExtend", "DeadbandRetract", *(f"FlowCoefExtend{i}" for i in range(4)),
             *(f"FlowCoefRetract{i}" for i in range(4)))
ENUM_KEYS = {"FailSafeState", "ActiveProgram"}   # a `FailSafeMode` and a `ValveProgram`


@dataclass(frozen=True)
class ParamDef:
    pid: int
    name: str
    minimum: float
    maximum: float
    unit: str


def parameter_defs(codec: Codec, valve_number: int) -> dict[int, ParamDef]:
    spec = codec.message(f"ParamRequest_{valve_number}")
    return {next(iter(s.mux_ids)): ParamDef(next(iter(s.mux_ids)), s.name, s.minimum, s.maximum, s.unit)
            for s in spec.signals if s.mux_ids}


def factory_defaults(joint: JointSpec) -> dict[str, float]:
    """The set a valve starts with before anything was committed."""
    values = dict(zip(FLOW_KEYS, joint.flow.constants(), strict=True))
    values.update({
        "DampGainExtend": 0.0, "DampGainRetract": 0.0, "DampTauExtend": 0.1, "DampTauRetract": 0.1,
        "JointKp": 1.0, "JointKi": 0.2, "CommandTimeout": 0.1, "FailSafeState": FailSafeMode.Block,
        "ActiveProgram": ValveProgram.Factory, "SpoolMonitorTolerance": 0.15, "SpoolMonitorTime": 0.5,
        "HysteresisBand": 0.01,
    })
    return values


class ValveParameters:
    def __init__(self, defs: dict[int, ParamDef], defaults: dict[str, float]):
        missing = {d.name for d in defs.values()} - set(defaults)
        if missing:
            raise ValueError(f"no default for parameter(s) {', '.join(sorted(missing))}")
        self.defs = defs
        self.by_name = {d.name: d for d in defs.values()}
        self.defaults = dict(defaults)
        self.values = dict(defaults)
        self.version = 0

    def get(self, pid: int) -> tuple[int, float]:
        """(`ParamStatus`, value)."""
        d = self.defs.get(pid)
        return (ParamStatus.UnknownParameter, 0.0) if d is None else (ParamStatus.Ok, self.values[d.name])

    def set(self, pid: int, value: float) -> int:
        """The `ParamStatus` of writing `value` (not committed)."""
        d = self.defs.get(pid)
        if d is None:
            return ParamStatus.UnknownParameter
        if not (d.minimum <= value <= d.maximum) or (d.name in ENUM_KEYS and value != int(value)):
            return ParamStatus.OutOfRange
        self.values[d.name] = value
        return ParamStatus.Ok

    def validate(self, values: dict[str, float] | None = None) -> str | None:
        """Why the set cannot be used, or None."""
        values = self.values if values is None else values
        for name, value in values.items():
            d = self.by_name.get(name)
            if d is None:
                return f"unknown parameter {name}"
            if not d.minimum <= value <= d.maximum:
                return f"{name} = {value} outside [{d.minimum}, {d.maximum}]"
        try:
            FlowCharacteristic.from_constants([values[k] for k in FLOW_KEYS])
        except ValueError as exc:
            return f"flow characteristic: {exc}"
        return None

    def flow_characteristic(self) -> FlowCharacteristic:
        return FlowCharacteristic.from_constants([self.values[k] for k in FLOW_KEYS])

    def restore_defaults(self) -> None:
        self.values = dict(self.defaults)
