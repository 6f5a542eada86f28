"""The controller's supervisor on its own: start-up grace, lost and faulted valves, a lost operator only while
moving, a calibration that leaves the valves alone, the controller's own bus-off, and the DTCs each fault raises
as dbc/INTERFACE.md's table gives them (SPN, FMI written out here, not taken from the code)."""

from cranehil.dbc.vocabulary import JOINT_SENSORS, ValveMode
from cranehil.gateway.supervisor import Faults, Supervisor
from cranehil.model.crane import CRANE_DIR, JOINTS, load_crane
from cranehil.runtime.can_errors import BusError
from cranehil.runtime.node import Subscription

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
HEALTHY = {"Mode": ValveMode.Operational, "FaultSpoolMonitor": 0, "FaultSensor": 0, "FaultCommandTimeout": 0}


def _subs():
    sensors = {j: Subscription("machine", JOINT_SENSORS[j], 0.05) for j in JOINTS}
    valves = {j: Subscription("machine", f"ValveStatus_{j}", 0.3) for j in JOINTS}
    operator, strain = Subscription("machine", "OperatorCommand", 0.15), Subscription("machine", "BeamStrain", 0.15)
    supervisor = Supervisor(CRANE, operator=operator, sensors=sensors, strain=strain, valves=valves)
    return supervisor, sensors, valves, operator


def _heard(subs, now, values=None, joint_values=None):
    for j, sub in subs.items():
        sub.values = values if values is not None else {JOINT_SENSORS[j]: joint_values[j]}
        sub.rx_time = now


def _update(supervisor, now, **kw):
    return supervisor.update(now, **{"compensating": False, "calibrating": False, "moving": False,
                                     "bus_error": None, **kw})


def _dtcs(faults):
    return {(d.spn, d.fmi) for d in faults.dtcs()}


def test_silent_inputs_are_starting_up_for_a_second_then_stale_sensors_and_lost_valves():
    supervisor, *_ = _subs()
    early = _update(supervisor, 0.5)
    assert early.starting_up and not early.blocking and not _dtcs(early)
    late = _update(supervisor, 1.2)
    assert not late.starting_up and late.stale and late.valve and late.blocking
    assert _dtcs(late) == {(520195, 9), (520198, 31)}


def test_a_valve_reporting_a_fault_is_booting_before_one_second_and_a_fault_after():
    supervisor, sensors, valves, _ = _subs()
    angles = {j: 0.5 * (CRANE.joint(j).minimum + CRANE.joint(j).maximum) for j in JOINTS}
    for now in (0.5, 1.2):
        _heard(sensors, now, joint_values=angles)
        _heard(valves, now, HEALTHY)
        valves["elbow"].values = {**HEALTHY, "FaultSpoolMonitor": 1}
        faults = _update(supervisor, now)
        assert faults.valve == (now > 1.0) and faults.starting_up == (now < 1.0) and not faults.stale
    assert _update(supervisor, 1.2, calibrating=True) == Faults()   # the calibration tool has the valves


def test_a_lost_operator_is_a_fault_only_while_moving_and_does_not_block():
    supervisor, sensors, valves, operator = _subs()
    angles = {j: 0.5 * (CRANE.joint(j).minimum + CRANE.joint(j).maximum) for j in JOINTS}
    _heard(sensors, 2.0, joint_values=angles)
    _heard(valves, 2.0, HEALTHY)
    operator.values, operator.rx_time = {"Mode": 1}, 1.0
    assert _update(supervisor, 2.0) == Faults() and not supervisor.operator_ok(2.0)
    moving = _update(supervisor, 2.0, moving=True)
    assert moving.operator and not moving.blocking and _dtcs(moving) == {(520197, 9)}
    operator.rx_time = 1.95
    assert supervisor.operator_ok(2.0) and not _update(supervisor, 2.0, moving=True).operator


def test_an_implausible_sensor_and_the_controllers_own_bus_off_block():
    supervisor, sensors, valves, _ = _subs()
    beyond = {j: CRANE.joint(j).maximum + 1.0 for j in JOINTS}   # past every stop by more than the margin
    _heard(sensors, 2.0, joint_values=beyond)
    _heard(valves, 2.0, HEALTHY)
    faults = _update(supervisor, 2.0)
    assert faults.implausible and faults.blocking and _dtcs(faults) == {(520195, 2)}
    supervisor, sensors, valves, _ = _subs()
    _heard(sensors, 2.0, joint_values={j: 0.5 * (CRANE.joint(j).minimum + CRANE.joint(j).maximum) for j in JOINTS})
    _heard(valves, 2.0, HEALTHY)
    assert _update(supervisor, 2.0) == Faults()
    off = _update(supervisor, 2.0, bus_error=BusError(("bus-off",), "bus-off", None, None))
    assert off.bus_off and off.blocking and not _dtcs(off)   # bus-off is the node's network DTC, not this
