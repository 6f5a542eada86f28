"""The protocol's words, taken from the DBC: value tables as enums, the joints' sensor and lever signals, ranges.

Each enum is built once at import from one of the machine codec's value tables
(`SignalSpec.choices`), its members named and numbered as in the DBC; being
`IntEnum`s they compare equal to the decoded integers and encode as them.
Where the DBC repeats a table (per valve, per sensor, request and status) the
enum is read from one copy; `tests/dbc/test_vocabulary.py` checks every copy.
`JOINT_SENSORS`, `JOINT_PRESSURES` and `JOINT_LEVERS` name, per joint, the
message that measures it, the one with its cylinder's pressures and the
operator's lever signal that drives it; `signal_range` gives a
signal's DBC range for the nodes to clamp what they send, looked up once.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

from .codec import Codec, machine_codec

_MACHINE = machine_codec()


def _table_enum(name: str, message: str, signal: str) -> type[IntEnum]:
    """An IntEnum of the value table of `message`.`signal` on the machine bus."""
    choices = _MACHINE.message(message).by_name[signal].choices
    if not choices:
        raise ValueError(f"{message}.{signal} has no value table in the DBC")
    return IntEnum(name, [(label, value) for value, label in sorted(choices.items())],
                   module=__name__, qualname=name)


# the Auxiliary Valve Command and Estimated Flow, per valve
ValveState = _table_enum("ValveState", "AuxValveCommand_0", "ValveState")
FailSafeMode = _table_enum("FailSafeMode", "AuxValveCommand_0", "FailSafeMode")   # also the FailSafeState parameter
LimitStatus = _table_enum("LimitStatus", "AuxValveEstimatedFlow_0", "LimitStatus")
# the joint velocity program's reference, the valve's status and damping, per valve
RefMode = _table_enum("RefMode", "JointVelocityReference_0", "RefMode")
ValveProgram = _table_enum("ValveProgram", "ValveStatus_0", "Program")        # also the ActiveProgram parameter
ValveMode = _table_enum("ValveMode", "ValveStatus_0", "Mode")
DampingDirection = _table_enum("DampingDirection", "ValveDamping_0", "Direction")
# the service tool's parameter and unlock exchanges, per valve
ParamCommand = _table_enum("ParamCommand", "ParamRequest_0", "Command")
ParamStatus = _table_enum("ParamStatus", "ParamResponse_0", "Status")
UnlockStep = _table_enum("UnlockStep", "ServiceUnlockRequest_0", "Step")
UnlockResult = _table_enum("UnlockResult", "ServiceUnlockResponse_0", "Result")
# the CAN sensors, the operator and the controller
SensorStatus = _table_enum("SensorStatus", "ShoulderAngle", "SensorStatus")
OperatorMode = _table_enum("OperatorMode", "OperatorCommand", "Mode")
DeadMan = _table_enum("DeadMan", "OperatorCommand", "DeadMan")
Strategy = _table_enum("Strategy", "OperatorSettings", "Strategy")          # also the controller's ActiveStrategy
OnOff = _table_enum("OnOff", "OperatorSettings", "DeflectionCompensation")   # and GainScheduling
ProgramChoice = _table_enum("ProgramChoice", "OperatorSettings", "ValveProgram")  # the operator picks the valves'
ControllerMode = _table_enum("ControllerMode", "ControllerStatus", "Mode")
Fmi = _table_enum("Fmi", "DM1", "FMI")
# the J1939-21 transport protocol's connection management
TpControl = _table_enum("TpControl", "TP_CM", "ControlByte")
TpAbortReason = _table_enum("TpAbortReason", "TP_CM", "AbortReason")

# joint → the CAN sensor message that measures it (its reading is the signal named as the message: rad, or m)
JOINT_SENSORS = {"slew": "SlewAngle", "shoulder": "ShoulderAngle", "elbow": "ElbowAngle",
                 "extension": "ExtensionLength"}
# cylinder joint → the message of its pressure sensors (at the cylinder and at the valve's ports)
JOINT_PRESSURES = {"shoulder": "CylinderPressures_Shoulder", "elbow": "CylinderPressures_Elbow",
                   "extension": "CylinderPressures_Extension"}
# joint → its lever's signal in OperatorLevers (%)
JOINT_LEVERS = {"slew": "SlewLever", "shoulder": "ShoulderLever", "elbow": "ElbowLever", "extension": "ExtensionLever"}


class SignalRange(NamedTuple):
    """A signal's range as the DBC gives it, in the signal's unit."""

    minimum: float
    maximum: float


def signal_range(codec: Codec, message: str, signal: str) -> SignalRange:
    """The DBC range of `message`.`signal` on `codec`'s bus (look it up once, not per frame)."""
    spec = codec.message(message).by_name[signal]
    return SignalRange(spec.minimum, spec.maximum)
