"""Controller supervision and modes on the bus: stale or implausible sensors and faulted or lost valves stop every
valve at once and raise DM1; releasing the dead-man ramps to a stop in the ramp time; the levers drive the valves
in manual mode; switching modes passes through a stop; calibration leaves the valves alone."""

import itertools
import math

import can
import pytest

from cranehil.dbc import dm1
from cranehil.dbc.vocabulary import JOINT_SENSORS, ControllerMode, Fmi, OperatorMode
from cranehil.gateway.controller_node import ControllerNode
from cranehil.gateway.setpoint import ramp_time_s
from cranehil.gateway.supervisor import AGREEMENT_S, STARTUP_GRACE_S, Faults
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.model.structure import estimate_hz
from cranehil.runtime.can_errors import CAN_ERR_BUSOFF, CAN_ERR_RESTARTED
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS, assert_takes_only_from_the_dbc_sender, private_ports

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
POSE = {"SlewAngle": 0.0, "ShoulderAngle": 0.5, "ElbowAngle": -0.6, "ExtensionLength": 3.0}
NEVER = 1e9


class Sensors(Node):
    """Publishes a fixed pose from the sensor addresses until `stop_s`; the elbow reads `jump` from `jump_s`."""

    def __init__(self, stop_s: float = NEVER, jump_s: float = NEVER, jump: float = 0.0, pose: dict | None = None):
        super().__init__("Plant", CODECS)
        pose = pose or POSE
        addr = CODECS["machine"].node_addresses
        for msg, src in (("SlewAngle", "SlewSensor"), ("ShoulderAngle", "ShoulderSensor"),
                         ("ElbowAngle", "ElbowSensor"), ("ExtensionLength", "LengthSensor")):
            def produce(now, m=msg):
                if now >= stop_s:
                    return None
                value = pose[m] + (jump if m == "ElbowAngle" and now >= jump_s else 0.0)
                return {m: value, "SensorStatus": 0}
            self.every("machine", msg, produce, source=addr[src])


class Valves(Node):
    """The four valves' status: operational; valve 2 reports a spool-monitor fault in [fault_s, clear_s) and
    valve 3 falls silent at `lost_s`."""

    def __init__(self, fault_s: float = NEVER, clear_s: float = NEVER, lost_s: float = NEVER):
        super().__init__("Valve0", CODECS)
        for n in range(4):
            def produce(now, n=n):
                if n == 3 and now >= lost_s:
                    return None
                return {"SpoolReference": 0.0, "SpoolPosition": 0.0, "Program": 0, "Mode": 1,
                        "FaultCommandTimeout": 0, "FaultSpoolMonitor": int(n == 2 and fault_s <= now < clear_s),
                        "FaultSequence": 0, "FaultSensor": 0, "FaultParameters": 0, "ServiceUnlocked": 0,
                        "ParamSetVersion": 1}
            self.every("machine", f"ValveStatus_{n}", produce, source=0x80 + n)


class Operator(Node):
    """`script(now)` gives (mode, dead-man, levers %) ; the tool-centre velocity is 0.1 m/s radially."""

    def __init__(self, script):
        super().__init__("Operator", CODECS, 0x28)
        self.every("machine", "OperatorCommand", lambda now: {
            "ToolVelocityX": 0.1, "ToolVelocityY": 0.0, "SlewRate": 0.0, "ShoulderThumbwheel": 0,
            "Mode": script(now)[0], "DeadMan": script(now)[1]})
        self.every("machine", "OperatorLevers", lambda now: {
            "SlewLever": 0, "ShoulderLever": 0, "ElbowLever": script(now)[2], "ExtensionLever": 0})
        self.avc = {n: self.subscribe("machine", f"AuxValveCommand_{n}") for n in range(4)}
        self.dm1 = self.subscribe("machine", "DM1")


def coordinated_until(release_s):
    return lambda now: (OperatorMode.Coordinated, 1 if now < release_s else 0, 0)


def run(script, duration_s, sensors=None, valves=None, others=()):
    ctrl = ControllerNode(CRANE, CODECS)
    op = Operator(script)
    trace = []

    def sample():
        trace.append((ctrl.now, ctrl.mode, ctrl.law.ramp.vx, {n: s.values and s.values["ValveState"]
                                                          for n, s in op.avc.items()},
                      {n: s.values and s.values["PortFlowCommandExt"] for n, s in op.avc.items()},
                      {n: s.rx_time for n, s in op.avc.items()}))
        return False

    runner = LocalRunner([sensors or Sensors(), valves or Valves(), *others, op, ctrl], private_ports(), 0.01,
                         clock_node=Node("RigClock", CODECS))
    runner.run_lockstep(duration_s, sample)
    return ctrl, op, trace


def first(trace, mode, after=0.0):
    return min(t for t, m, *_ in trace if m == mode and t >= after)


def blocked_after(trace, t0, until=NEVER):
    return all(set(states.values()) == {0} for t, _, _, states, *_ in trace if t0 + 0.03 < t < until)


def test_stale_sensors_block_all_valves_within_the_staleness_time_and_raise_dm1():
    ctrl, op, trace = run(coordinated_until(NEVER), 1.4, sensors=Sensors(stop_s=1.0))
    moving = [t for t, mode, vx, *_ in trace if mode == ControllerMode.Coordinated and vx > 0]
    assert moving and min(moving) < 0.2
    fault = first(trace, ControllerMode.Fault)
    # last sensor frame sent at 0.98 s, seen a tick later; stale after 3 x 20 ms, checked every 20 ms
    last_rx = 0.99
    assert last_rx + 0.06 < fault <= last_rx + 0.06 + ctrl.period_s + 1e-9
    assert blocked_after(trace, fault)
    assert dm1.dtc_of(op.dm1.values) == dm1.Dtc(dm1.SPN_SENSOR, Fmi.AbnormalUpdateRate, 1)


def test_dead_man_release_ramps_to_a_stop_in_the_ramp_time():
    _ctrl, _op, trace = run(coordinated_until(1.0), 2.5)
    speeds = [(t, vx) for t, _, vx, *_ in trace]
    at_release = max(vx for t, vx in speeds if t <= 1.02)
    assert at_release == pytest.approx(0.1)
    after = [vx for t, vx in speeds if t > 1.02]
    assert all(b <= a for a, b in itertools.pairwise(after)) and after[-1] == 0.0
    decel_time = min(t for t, vx in speeds if t > 1.0 and vx == 0.0) - 1.0
    f = estimate_hz(CRANE, CRANE.structure, POSE["ShoulderAngle"], POSE["ElbowAngle"],
                    POSE["ExtensionLength"], 0.0)[0]
    assert decel_time == pytest.approx(ramp_time_s(f), abs=0.05)   # t_r = 6/ω_n at this pose
    assert decel_time > 0.3
    assert first(trace, ControllerMode.Off, after=1.0) - 1.0 == pytest.approx(decel_time, abs=0.05)


def test_a_valve_fault_blocks_everything_at_once_and_latches_until_the_operator_selects_off():
    def script(now):
        return (OperatorMode.Off, 0, 0) if 2.0 <= now < 2.3 else (OperatorMode.Coordinated, 1, 0)
    ctrl, _op, trace = run(script, 3.0, valves=Valves(fault_s=1.0, clear_s=1.5))
    fault = first(trace, ControllerMode.Fault)
    assert 1.0 < fault <= 1.0 + 0.01 + ctrl.period_s + 1e-9
    assert blocked_after(trace, fault, until=2.3)
    seen = {m for t, m, *_ in trace if 1.6 < t < 2.0}
    assert seen == {ControllerMode.Fault}   # cleared, but latched while coordinated is still requested
    assert {m for t, m, *_ in trace if 2.05 < t < 2.3} == {ControllerMode.Off}
    assert first(trace, ControllerMode.Coordinated, after=2.3) < 2.4  # re-engaged
    assert ctrl.diagnostics is not None and not ctrl.faults.valve


def test_a_lost_valve_and_an_implausible_sensor_are_faults():
    ctrl, _, trace = run(coordinated_until(NEVER), 1.8, valves=Valves(lost_s=1.2))
    # last status at 1.1 s; stale after 3 x 100 ms
    assert 1.1 + 0.3 < first(trace, ControllerMode.Fault) <= 1.1 + 0.3 + 0.05
    assert ctrl.faults.valve
    ctrl, _, trace = run(coordinated_until(NEVER), 1.5, sensors=Sensors(jump_s=1.0, jump=0.05))
    assert 1.0 < first(trace, ControllerMode.Fault) < 1.1 and ctrl.mode == ControllerMode.Fault  # latched
    assert blocked_after(trace, first(trace, ControllerMode.Fault))


def test_manual_levers_drive_their_valve_and_switching_to_coordinated_passes_through_a_stop():
    def script(now):
        if now < 2.0:
            return OperatorMode.Manual, 1, -60
        return OperatorMode.Coordinated, 1, -60
    ctrl, _, trace = run(script, 3.5)
    manual = [(t, flows[2], states[2]) for t, m, _, states, flows, _ in trace
              if m == ControllerMode.Manual and flows[2]]
    assert manual[-1][1] == pytest.approx(60.0) and manual[-1][2] == 2   # retract at 60 % of rated flow
    ramp = ctrl.ramp_time_s
    reached = min(t for t, f, _ in manual if f >= 59.9)
    assert reached == pytest.approx(0.6 * ramp + manual[0][0], abs=0.1)    # a full stroke per ramp time
    stopping = first(trace, ControllerMode.Stopping, after=2.0)
    off = first(trace, ControllerMode.Off, after=stopping)
    assert off - stopping == pytest.approx(0.6 * ramp, abs=0.06)
    assert stopping < off < first(trace, ControllerMode.Coordinated, after=2.0)


def test_calibration_mode_sends_the_valves_nothing():
    def script(now):
        return (OperatorMode.Coordinated, 1, 0) if now < 1.0 else (OperatorMode.Calibration, 0, 0)
    _ctrl, _op, trace = run(script, 3.0)
    assert first(trace, ControllerMode.Stopping, after=1.0) < 1.05
    calibrating = first(trace, ControllerMode.Calibration)
    last_avc = max(max(v for v in rx.values() if v is not None) for t, *_, rx in trace if any(rx.values()))
    assert last_avc < calibrating + 0.03
    assert math.isfinite(calibrating)


class AnalogInputs(Node):
    """Each valve's analog input of its joint (from the valve's address): the pose, but `joint`'s reads `offset`
    (rad or m) more in [from_s, until_s)."""

    def __init__(self, joint: str, offset: float, from_s: float = NEVER, until_s: float = NEVER):
        super().__init__("Valve1", CODECS)   # a name the lockstep knows
        addr = CODECS["machine"].node_addresses
        for j, message in JOINT_SENSORS.items():
            n = CRANE.joint(j).valve_number

            def produce(now, j=j, message=message):
                off = offset if j == joint and from_s <= now < until_s else 0.0
                return {"Input1Converted": POSE[message] + off, "Input2Converted": 0.0, "Input1Voltage": 2.5,
                        "Input2Voltage": 2.5}
            self.every("machine", f"ValveAnalogInputs_{n}", produce, source=addr[f"Valve{n}"])


# what the valve's analog input may read beside the CAN sensor: two samples taken up to 30 ms apart on a joint
# moving at full speed (1.5 mrad, 6 mm); and what a sensor zeroed 1.1° or 5 cm off (or stuck) reads beside it
SAMPLING_SKEW = {"slew": 0.0015, "shoulder": 0.0015, "elbow": 0.0015, "extension": 0.006}
MIS_ZEROED = {"slew": 0.02, "shoulder": 0.02, "elbow": 0.02, "extension": 0.05}
ANALOG_PERIOD_S = CODECS["machine"].message("ValveAnalogInputs_0").cycle_time_s   # 0.2 s


@pytest.mark.parametrize("joint", list(JOINT_SENSORS))
@pytest.mark.parametrize("case", ["disagree", "agree", "glitch"])
def test_a_sensor_that_disagrees_with_its_valves_analog_input_for_longer_than_the_filter_is_a_fault(joint, case):
    """The CAN sensor against the valve's analog input of the same joint (compared as each analog frame arrives,
    every 0.2 s): off by a mis-zeroing from 0.9 s on, the first comparison more than the filter time (0.3 s)
    after the first disagreeing one is a fault; within the sampling skew, never; off for two frames only (0.2 s,
    shorter than the filter), a glitch: no fault."""
    offset, until_s = {"disagree": (MIS_ZEROED[joint], NEVER), "agree": (SAMPLING_SKEW[joint], NEVER),
                       "glitch": (MIS_ZEROED[joint], 1.3)}[case]
    ctrl, op, trace = run(coordinated_until(NEVER), 2.2, others=[AnalogInputs(joint, offset, 0.9, until_s)])
    analog = ctrl.subscription("machine", f"ValveAnalogInputs_{CRANE.joint(joint).valve_number}")
    assert analog.count >= 10   # compared all along
    assert first(trace, ControllerMode.Coordinated) < 0.1 + STARTUP_GRACE_S
    assert ControllerMode.Fault not in {m for t, m, *_ in trace if t < 1.0}
    if case != "disagree":
        assert ControllerMode.Fault not in {m for _, m, *_ in trace} and ctrl.faults == Faults()
        assert ctrl.mode == ControllerMode.Coordinated
        return
    assert ControllerMode.Fault in {m for _, m, *_ in trace}, ctrl.faults
    fault = first(trace, ControllerMode.Fault)
    # the first disagreeing frame at 1.0 s, seen at 1.01 s; the first after the filter time at 1.4 s
    assert 1.0 + AGREEMENT_S < fault <= 1.01 + AGREEMENT_S + ANALOG_PERIOD_S + ctrl.period_s + 1e-9
    assert ctrl.faults.implausible and ctrl.mode == ControllerMode.Fault   # latched
    assert blocked_after(trace, fault)
    assert dm1.dtc_of(op.dm1.values) == dm1.Dtc(dm1.SPN_SENSOR, Fmi.Erratic, 1)   # on the bus


class ForeignSensor(Node):
    """Another node at 0x99 that sends ElbowAngle too, 2 rad off the real one."""

    def __init__(self):
        super().__init__("Foreign", CODECS, 0x99)
        self.every("machine", "ElbowAngle", lambda now: {"ElbowAngle": POSE["ElbowAngle"] + 2.0, "SensorStatus": 0})


def test_the_controller_takes_each_sensor_only_from_its_address():
    """Were the stranger's readings taken, the elbow would jump 2 rad every cycle: implausible, a fault. Ignored,
    the crane moves on, and DM1 names the foreign sender."""
    ctrl = ControllerNode(CRANE, CODECS)
    op = Operator(coordinated_until(NEVER))
    LocalRunner([Sensors(), Valves(), ForeignSensor(), op, ctrl], private_ports(), 0.01).run_in_process(1.0)
    assert ctrl.mode == ControllerMode.Coordinated and ctrl.faults == Faults()
    assert ctrl._sensors["elbow"].values["ElbowAngle"] == pytest.approx(POSE["ElbowAngle"], abs=1e-3)
    assert ctrl._sensors["elbow"].foreign >= 45
    assert dm1.Dtc(dm1.SPN_FOREIGN_SENDER, Fmi.NetworkDataError) in [dm1.Dtc(d.spn, d.fmi) for d in ctrl.dtcs()]


@pytest.mark.parametrize("name", sorted(s.name for s in ControllerNode(CRANE, CODECS).subscriptions()))
def test_every_message_the_controller_takes_it_takes_only_from_the_sender_the_dbc_names(name):
    """Each subscription (operator, sensors, strain, pressures, valve status and analog inputs): after a frame
    from the DBC's sender, the same message from every other node of the bus and from a stranger, saying
    something else, leaves what the controller holds as it was; each is counted as foreign."""
    assert_takes_only_from_the_dbc_sender(ControllerNode(CRANE, CODECS), name)


class Driver(Node):
    """The controller's CAN driver, reporting its interface by error frames (linux/can/error.h): bus-off at
    0.5 s, restarted (restart-ms) at 0.8 s."""

    def __init__(self):
        super().__init__("ServiceTool", CODECS)   # any rig participant: lockstep acknowledges by name

    def step(self, now):
        for at, error_class in ((0.5, CAN_ERR_BUSOFF), (0.8, CAN_ERR_RESTARTED)):
            if abs(now - at) < 1e-6:
                self.send_frame("machine", can.Message(arbitration_id=error_class, is_error_frame=True,
                                                       data=bytes(8)))


def test_a_bus_off_of_its_own_interface_is_a_fault_reported_once_the_driver_has_restarted_it():
    ctrl = ControllerNode(CRANE, CODECS)
    seen = []

    def sample():
        seen.append((ctrl.now, ctrl.mode, [dm1.Dtc(d.spn, d.fmi) for d in ctrl.dtcs()], ctrl.faults.bus_off))
        return False

    nodes = [Sensors(), Valves(), Driver(), Operator(coordinated_until(NEVER)), ctrl]
    LocalRunner(nodes, private_ports(), 0.01, clock_node=Node("RigClock", CODECS)).run_lockstep(1.2, sample)
    bus_off = dm1.Dtc(dm1.SPN_NETWORK, Fmi.SpecialInstructions)
    fault = min(t for t, mode, *_ in seen if mode == ControllerMode.Fault)
    assert 0.5 < fault <= 0.53   # the error frame is heard a tick after the driver sent it
    assert all(bus_off in dtcs and flag for t, _, dtcs, flag in seen if 0.52 <= t <= 0.8)
    after = [(mode, dtcs, flag) for t, mode, dtcs, flag in seen if t > 0.82]
    assert after and all(bus_off not in dtcs and not flag for _, dtcs, flag in after)
    assert all(mode == ControllerMode.Fault for mode, _, _ in after)   # latched until the operator selects Off
