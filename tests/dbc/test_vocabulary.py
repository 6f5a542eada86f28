"""The protocol's words in the code are the DBC's: every value table as an enum in every copy, the joint maps,
the ranges the nodes clamp to. The DBC is read here with cantools, not through `vocabulary` or the codec."""

import pickle
from enum import IntEnum

import cantools
import pytest

from cranehil.dbc import MACHINE_DBC, RIG_DBC, vocabulary
from cranehil.dbc.vocabulary import (
    JOINT_LEVERS,
    JOINT_PRESSURES,
    JOINT_SENSORS,
    ControllerMode,
    DampingDirection,
    DeadMan,
    FailSafeMode,
    Fmi,
    LimitStatus,
    OnOff,
    OperatorMode,
    ParamCommand,
    ParamStatus,
    ProgramChoice,
    RefMode,
    SensorStatus,
    Strategy,
    TpAbortReason,
    TpControl,
    UnlockResult,
    UnlockStep,
    ValveMode,
    ValveProgram,
    ValveState,
)
from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.gateway.controller_node import ControllerNode
from cranehil.model.crane import CRANE_DIR, JOINTS, load_crane
from cranehil.rig.plant.plant_node import PRESSURE_SIGNALS, PlantNode
from cranehil.rig.scenario import VALVE_PROGRAMS
from tests.runtime.helpers import CODECS

MACHINE = cantools.database.load_file(str(MACHINE_DBC))
RIG = cantools.database.load_file(str(RIG_DBC))
CRANE = load_crane(CRANE_DIR / "hmf680.toml")
SENSOR_MESSAGES = ("SlewAngle", "ShoulderAngle", "ElbowAngle", "ExtensionLength", "BeamStrain")


def per_valve(message: str, signal: str) -> list[tuple[str, str]]:
    return [(f"{message}_{n}", signal) for n in range(4)]


# every (message, signal) of the DBC with a value table, by the enum that names its values
TABLES = {
    ValveState: per_valve("AuxValveCommand", "ValveState") + per_valve("AuxValveEstimatedFlow", "ValveState"),
    FailSafeMode: per_valve("AuxValveCommand", "FailSafeMode") + per_valve("AuxValveEstimatedFlow", "FailSafeMode"),
    LimitStatus: per_valve("AuxValveEstimatedFlow", "LimitStatus") + per_valve("AuxValveMeasuredFlow", "LimitStatus"),
    RefMode: per_valve("JointVelocityReference", "RefMode"),
    ValveProgram: per_valve("ValveStatus", "Program"),
    ValveMode: per_valve("ValveStatus", "Mode"),
    DampingDirection: per_valve("ValveDamping", "Direction"),
    ParamCommand: per_valve("ParamRequest", "Command"),
    ParamStatus: per_valve("ParamResponse", "Status"),
    UnlockStep: per_valve("ServiceUnlockRequest", "Step"),
    UnlockResult: per_valve("ServiceUnlockResponse", "Result"),
    SensorStatus: [(m, "SensorStatus") for m in SENSOR_MESSAGES],
    OperatorMode: [("OperatorCommand", "Mode")],
    DeadMan: [("OperatorCommand", "DeadMan")],
    Strategy: [("OperatorSettings", "Strategy"), ("ControllerStatus", "ActiveStrategy")],
    OnOff: [("OperatorSettings", "DeflectionCompensation"), ("OperatorSettings", "GainScheduling")],
    ProgramChoice: [("OperatorSettings", "ValveProgram")],
    ControllerMode: [("ControllerStatus", "Mode")],
    Fmi: [("DM1", "FMI"), *((f"DM1_Valve{n}", "FMI") for n in range(4))],   # and the per-sender copies of DM1
    TpControl: [("TP_CM", "ControlByte"), *((f"TP_CM_Valve{n}", "ControlByte") for n in range(4))],
    TpAbortReason: [("TP_CM", "AbortReason"), *((f"TP_CM_Valve{n}", "AbortReason") for n in range(4))],
}


def dbc_signal(db, message: str, signal: str):
    return db.get_message_by_name(message).get_signal_by_name(signal)


def dbc_table(message: str, signal: str) -> dict[int, str]:
    return {int(value): str(name) for value, name in (dbc_signal(MACHINE, message, signal).choices or {}).items()}


def dbc_range(db, message: str, signal: str) -> tuple[float, float]:
    s = dbc_signal(db, message, signal)
    return float(s.minimum), float(s.maximum)


@pytest.mark.parametrize("enum", TABLES, ids=lambda e: e.__name__)
def test_every_enum_is_its_dbc_value_table_in_every_copy(enum):
    members = {m.value: m.name for m in enum}
    for message, signal in TABLES[enum]:
        assert dbc_table(message, signal) == members, f"{enum.__name__} against {message}.{signal}"
    assert pickle.loads(pickle.dumps(enum(min(members)))) is enum(min(members))   # scenarios cross processes


def test_every_value_table_of_the_dbc_has_an_enum_and_every_enum_is_checked():
    tables = {(m.name, s.name) for db in (MACHINE, RIG) for m in db.messages for s in m.signals if s.choices}
    assert tables == {place for places in TABLES.values() for place in places}
    enums = {v for v in vars(vocabulary).values() if isinstance(v, type) and issubclass(v, IntEnum)} - {IntEnum}
    assert enums == set(TABLES)


def test_the_tables_that_carry_each_others_values_agree():
    # the operator's choice of program becomes the valves' ActiveProgram parameter (rig/system/assembly.py)
    assert set(VALVE_PROGRAMS) <= {p.name for p in ProgramChoice}
    assert all(ValveProgram[name] == ProgramChoice[name] for name in VALVE_PROGRAMS)
    for n in range(4):   # the parameters hold table values: FailSafeState is echoed as FailSafeMode
        assert dbc_range(MACHINE, f"ParamRequest_{n}", "FailSafeState") == (FailSafeMode.Block, FailSafeMode.Float)
        assert dbc_range(MACHINE, f"ParamRequest_{n}", "ActiveProgram") == (min(ValveProgram), max(ValveProgram))


# joint → its sensor's message (and reading signal, named as the message) and the DBC node that sends it, its
# lever's signal in OperatorLevers, its cylinder's pressure message (PROTOCOL.md); the slew has no cylinder
JOINT_MAP = {"slew": ("SlewAngle", "SlewSensor", "SlewLever", None),
             "shoulder": ("ShoulderAngle", "ShoulderSensor", "ShoulderLever", "CylinderPressures_Shoulder"),
             "elbow": ("ElbowAngle", "ElbowSensor", "ElbowLever", "CylinderPressures_Elbow"),
             "extension": ("ExtensionLength", "LengthSensor", "ExtensionLever", "CylinderPressures_Extension")}


def test_the_joint_maps_name_each_joints_own_dbc_sensor_message_lever_signal_and_pressures():
    """By identity, not by unit (the shoulder's and the elbow's sensors are both in rad): each joint's names, and
    the DBC's own words for them (its comments name the joint)."""
    assert tuple(JOINT_SENSORS) == tuple(JOINT_LEVERS) == tuple(JOINTS) == tuple(JOINT_MAP)
    assert {j: sensor for j, (sensor, *_) in JOINT_MAP.items()} == JOINT_SENSORS
    assert {j: lever for j, (_, _, lever, _) in JOINT_MAP.items()} == JOINT_LEVERS
    assert {j: pressures for j, (*_, pressures) in JOINT_MAP.items() if pressures} == JOINT_PRESSURES
    for joint, (message, sender, lever, pressures) in JOINT_MAP.items():
        word = joint.capitalize()
        sensor = MACHINE.get_message_by_name(message)
        assert sensor.senders == [sender] and sensor.comment.startswith(f"{word} ")
        reading = dbc_signal(MACHINE, message, message)   # the reading is the signal named as its message
        assert reading.comment.startswith(f"{word} ") and reading.unit == ("m" if joint == "extension" else "rad")
        lever_signal = dbc_signal(MACHINE, "OperatorLevers", lever)
        assert lever_signal.comment == f"Manual lever, {joint}." and lever_signal.unit == "%"
        if pressures:
            assert MACHINE.get_message_by_name(pressures).comment == f"{word} cylinder pressures."


def produce(node, message: str) -> dict[str, float]:
    """What `node` sends as `message` now."""
    return next(c.producer for c in node._cyclic if c.spec.name == message)(node.now)


@pytest.mark.parametrize("sign", [1, -1])
def test_the_valve_clamps_what_it_sends_to_the_dbc_ranges(sign, monkeypatch):
    n = CRANE.joint("shoulder").valve_number   # pressure on its second input
    valve = ValveNode(CRANE.joint("shoulder"), ValveSettings(n, 0x80 + n), CODECS)
    monkeypatch.setattr(valve, "_pct", lambda flow_m3s: sign * 1e3)   # any flow is 1000 % of rated, + extend
    valve.force, valve.position, valve.spool_position = sign * 1e9, 0.0, sign * 5.0
    valve.voltages = (sign * 99.0, -sign * 99.0)

    def bound(message: str, signal: str, s: int = sign) -> float:
        return dbc_range(MACHINE, f"{message}_{n}", signal)[s > 0]

    flowing, other = ("Extend", "Retract")[::sign]
    for message in ("AuxValveEstimatedFlow", "AuxValveMeasuredFlow"):
        kind = message.removeprefix("AuxValve")
        assert produce(valve, f"{message}_{n}")[f"{flowing}{kind}"] == bound(message, f"{flowing}{kind}", 1)
        assert produce(valve, f"{message}_{n}")[f"{other}{kind}"] == 0
    assert produce(valve, f"AuxValveMeasuredFlow_{n}")["ExtendPortPressure"] == bound("AuxValveMeasuredFlow",
                                                                                      "ExtendPortPressure")
    assert produce(valve, f"ValveStatus_{n}")["SpoolPosition"] == bound("ValveStatus", "SpoolPosition")
    inputs = produce(valve, f"ValveAnalogInputs_{n}")
    assert inputs["Input1Voltage"] == bound("ValveAnalogInputs", "Input1Voltage")
    assert inputs["Input2Voltage"] == bound("ValveAnalogInputs", "Input2Voltage", -sign)


@pytest.mark.parametrize("sign", [1, -1])
def test_the_controller_clamps_what_it_sends_to_the_dbc_ranges(sign):
    ctrl = ControllerNode(CRANE, CODECS)
    ctrl._settings.values = {"ValveProgram": ProgramChoice.JointVelocity}
    ctrl.rates = dict.fromkeys(JOINTS, sign * 50.0)
    ctrl.law.theta_d, ctrl.natural_frequency_hz = sign * 7.0, 99.0
    for joint in JOINTS:
        message = f"JointVelocityReference_{CRANE.joint(joint).valve_number}"
        assert produce(ctrl, message)["JointVelocityRef"] == dbc_range(MACHINE, message, "JointVelocityRef")[sign > 0]
    status = produce(ctrl, "ControllerStatus")
    assert status["DeflectionEstimate"] == dbc_range(MACHINE, "ControllerStatus", "DeflectionEstimate")[sign > 0]
    assert status["NaturalFrequency"] == dbc_range(MACHINE, "ControllerStatus", "NaturalFrequency")[1]


class ExtremePlant:
    """Every quantity far beyond what its signal can carry, with the sign given."""

    def __init__(self, sign: int):
        self.pump_pressure = self.pump_flow_delivered = self.pump_energy_j = sign * 1e15
        self.load_sensing_energy_j = self.actuator_energy_j = sign * 1e15
        self.sign = sign

    def strain(self) -> float:
        return self.sign * 1e9

    def pressures(self, joint: str) -> tuple[float, float]:
        return self.sign * 1e12, self.sign * 1e12

    def valve_flow(self, joint: str) -> float:
        return 0.0

    def burst_ports(self, joint: str) -> tuple[bool, bool]:
        return False, False

    def elbow_torque(self) -> float:
        return self.sign * 1e12

    def deflection(self) -> float:
        return 0.0

    def shoulder_deflection(self) -> float:
        return 0.0


@pytest.mark.parametrize("sign", [1, -1])
def test_the_plant_clamps_what_it_sends_to_the_dbc_ranges(sign):
    node = PlantNode(CRANE, CODECS, {"slew": 0.0, "shoulder": 0.5, "elbow": -0.8, "extension": 3.0}, seed=1)
    node.plant = ExtremePlant(sign)
    end = sign > 0
    assert produce(node, "BeamStrain")["BeamStrain"] == dbc_range(MACHINE, "BeamStrain", "BeamStrain")[end]
    for message in JOINT_PRESSURES.values():
        values = produce(node, message)
        assert all(values[s] == dbc_range(MACHINE, message, s)[end] for s in PRESSURE_SIGNALS), message
    both = [("PlantHydraulics", "PumpFlowDelivered"), ("PlantEnergy", "ActuatorWork"),
            ("PlantDeflection", "ElbowTorque")]
    upper = [("PlantHydraulics", "PumpPressure"), ("PlantHydraulics", "PumpEnergy"),
             ("PlantEnergy", "LoadSensingEnergy")]   # nothing physical goes below their minimum (0)
    for message, signal in both + (upper if end else []):
        assert produce(node, message)[signal] == dbc_range(RIG, message, signal)[end], signal
