"""The valve on the buses: command time-out to the cycle in lockstep, counter/checksum rejection, DM1, damping at
rest."""

import math

import can
import pytest

from cranehil.dbc import dm1
from cranehil.dbc.vocabulary import Fmi, ValveMode, ValveState
from cranehil.firmware_sim.valve_node import VALVE_BASE_ADDRESS, ValveNode, ValveSettings
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.runtime.diagnostics import listen_dm1
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS, assert_takes_only_from_the_dbc_sender, private_ports

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
VALVE = 1
AVC = f"AuxValveCommand_{VALVE}"


class Commander(Node):
    """Sends the valve's command until `stop_s`, optionally corrupting it, and listens to the valve."""

    period_s = 0.01

    def __init__(self, stop_s: float, corrupt: str | None = None):
        super().__init__("Controller", CODECS, 0x20)
        self.stop_s, self.corrupt = stop_s, corrupt
        self.sent_at = []
        self.dm1_log = []   # (time, sender, its active DTCs): every DM1, a single frame or a BAM transfer
        listen_dm1(self, lambda source, dtcs, now: self.dm1_log.append((now, source, dtcs)))
        self.status = self.subscribe("machine", f"ValveStatus_{VALVE}")
        self.every("machine", AVC, self.command)

    def command(self, now):
        if now > self.stop_s + 1e-9:
            return None
        values = {"PortFlowCommand": 20, "ValveState": 1, "FailSafeMode": 0, "PortFlowCommandExt": 20}
        if self.corrupt is None:
            self.sent_at.append(now)
            return values
        codec = CODECS["machine"]
        counter = len(self.sent_at) % 16 if self.corrupt == "checksum" else 7  # "counter": frozen at 7
        self.sent_at.append(now)
        data = bytearray(codec.encode(AVC, {**values, "Counter": counter}))
        if self.corrupt == "checksum":
            data[7] ^= 0x5A
        self.send_frame("machine", can.Message(arbitration_id=codec.arbitration_id(codec.message(AVC), 0x20),
                                               data=bytes(data), is_extended_id=True))
        return None


def run(commander, duration_s=0.6, timeout_s=0.1):
    valve = ValveNode(CRANE.joint("shoulder"), ValveSettings(VALVE, 0x81), CODECS)
    valve.watchdog.timeout_s = timeout_s
    trace = []

    def sample():
        trace.append((valve.now, valve.mode, valve.spool_reference))
        return False

    runner = LocalRunner([commander, valve], private_ports(), 0.01, clock_node=Node("RigClock", CODECS))
    runner.run_lockstep(duration_s, sample)
    return valve, trace


def test_fail_safe_within_time_out_plus_one_cycle_with_dm1():
    commander = Commander(stop_s=0.2)
    valve, trace = run(commander)
    operational = [t for t, mode, _ in trace if mode == ValveMode.Operational]
    assert operational and min(operational) <= 0.05 and all(s > 0.1 for t, m, s in trace if m == ValveMode.Operational)
    last_rx = commander.sent_at[-1] + 0.01  # one tick on the bus
    failsafe = min(t for t, mode, _ in trace if mode == ValveMode.FailSafe)
    assert last_rx + 0.1 < failsafe <= last_rx + 0.1 + valve.period_s + 1e-9
    assert all(s == 0.0 for t, _, s in trace if t >= failsafe)
    dtcs = [d for _, source, d in commander.dm1_log if source == 0x81]
    assert dtcs[0] == []  # before the trip: DM1 with no active fault
    assert any(dm1.Dtc(dm1.SPN_COMMAND_TIMEOUT, Fmi.AbnormalUpdateRate, 1) in d for d in dtcs)
    assert commander.status.values["FaultCommandTimeout"] == 1 and commander.status.values["Mode"] == ValveMode.FailSafe


@pytest.mark.parametrize("corrupt", ["checksum", "counter"])
def test_bad_checksum_or_frozen_counter_never_drives_the_spool(corrupt):
    commander = Commander(stop_s=10.0, corrupt=corrupt)
    valve, trace = run(commander, duration_s=0.4)
    assert all(mode != ValveMode.Operational and spool == 0.0 for _, mode, spool in trace)
    assert valve.subscription("machine", AVC).rejected >= 15
    assert commander.status.values["FaultSequence"] == 1
    assert dm1.SPN_COMMAND_SEQUENCE in [d.spn for d in commander.dm1_log[-1][2]]


class RingingBeam(Node):
    """The controller's side (a blocked port, scheduled damping gains) and the plant's (a centred spool, a fixed
    position, a piston pressure ringing 20 bar about 60 bar at 1.5 Hz) of one valve at rest."""

    period_s = 0.01

    def __init__(self, state: int, gain: float, shorted: bool = False):
        super().__init__("Controller", CODECS, 0x20)
        self.state, self.gain, self.shorted = state, gain, shorted
        self._turn = 0
        self.every("machine", AVC, lambda now: {"PortFlowCommand": 0, "ValveState": self.state, "FailSafeMode": 0,
                                                "PortFlowCommandExt": 0})
        self.every("machine", f"ValveDamping_{VALVE}", self._damping)
        self.every("rig", f"ValveInputs_{VALVE}", self._inputs)

    def _damping(self, now):
        self._turn ^= 1
        return {"Direction": self._turn, "DampGain": self.gain, "DampTau": 0.3}

    def _inputs(self, now):
        ringing = math.sin(2 * math.pi * 1.5 * now)
        volts = 0.5 + 4.0 * (60e5 + 20e5 * ringing) / 40e6   # the 0-400 bar transducer's 0.5-4.5 V
        if self.shorted:   # the force wire shorted to the supply: implausible volts that still move
            volts = 5.2 + 0.2 * ringing
        return {"SpoolPosition": 0.0, "AnalogInput1": 2.5, "AnalogInput2": volts}


@pytest.mark.parametrize(("state", "gain", "shorted", "damps"), [
    (ValveState.Blocked, 7e-8, False, True),     # held, with the controller's gains: it meters against the ringing
    (ValveState.Blocked, 0.0, False, False),     # the factory's zero gains: the spool stays centred
    (ValveState.Floating, 7e-8, False, False),   # a floating port is left alone
    (ValveState.Blocked, 7e-8, True, False),     # a faulty force input damps nothing
])
def test_damping_at_rest_meters_only_a_held_port_with_gains_and_a_sound_force_input(state, gain, shorted, damps):
    _, trace = run(RingingBeam(state, gain, shorted), duration_s=3.0, timeout_s=0.5)
    spools = [s for t, _, s in trace if t > 1.0]
    assert (max(spools) > 0.1 and min(spools) < -0.1) is damps   # both ways, past the dead-band
    assert damps or all(s == 0.0 for s in spools)


class Stranger(Node):
    """A second node at 0x99 sending the valve's command, with its own valid counter and checksum: full extend."""

    period_s = 0.01

    def __init__(self):
        super().__init__("Stranger", CODECS, 0x99)
        self.every("machine", AVC, lambda now: {"PortFlowCommand": 100, "ValveState": 1, "FailSafeMode": 0,
                                                "PortFlowCommandExt": 100})


def test_a_valve_takes_commands_only_from_its_controller():
    """ISO 11783 matches PGNs whatever the sender, which is right for decoding and wrong for authority: a stranger
    at 0x99 commanding full flow is ignored, counted and named in DM1, and the controller's own stream (20 %) is
    untouched, its counter check never mixed with the stranger's."""
    valve = ValveNode(CRANE.joint("shoulder"), ValveSettings(VALVE, 0x80 + VALVE), CODECS)
    commander, stranger = Commander(stop_s=math.inf), Stranger()
    refs = []
    runner = LocalRunner([commander, stranger, valve], private_ports(), 0.01)
    runner.run_in_process(1.5, lambda: refs.append(valve.spool_reference))
    assert valve.watchdog.trips == 0 and not valve.sequence_fault   # the controller's stream stayed valid
    assert valve.subscription("machine", AVC).foreign >= 70   # every one of its frames (20 ms cycle)
    moving = refs[10:45]   # (no plant here: the spool monitor stops the valve after 0.5 s)
    assert max(moving) < 0.5 and min(moving) > 0.05               # 20 % of the flow: never the stranger's 100 %
    assert dm1.Dtc(dm1.SPN_FOREIGN_SENDER, Fmi.NetworkDataError) in [dm1.Dtc(d.spn, d.fmi) for d in valve.dtcs()]


def numbered_valve(n: int) -> ValveNode:
    joint = next(j for j, spec in CRANE.joints.items() if spec.valve_number == n)
    return ValveNode(CRANE.joint(joint), ValveSettings(n, VALVE_BASE_ADDRESS + n), CODECS)


def message_kind(name: str) -> str:
    """A per-valve message's name without its valve number."""
    head, _, tail = name.rpartition("_")
    return head if tail.isdigit() else name


# The valve's J1939 messages it takes from any sender, by design: network management (any node contends for an
# address, J1939-81; any node may request one, J1939-21) and the service exchange (a tool at any address may ask;
# the seed-and-key decides what it may do, and makes the tool that unlocked it a commander). Every other one is
# for control, taken only from the controller it serves (README: "a valve its controller's commands").
OPEN_TO_ANY_SENDER = {"AddressClaimed", "Request", "ParamRequest", "ServiceUnlockRequest"}
VALVE_NUMBERS = sorted(spec.valve_number for spec in CRANE.joints.values())


def j1939_subscriptions(valve: ValveNode) -> list[str]:
    """What the valve subscribes to with a sender in the identifier (the rig bus's frames carry none)."""
    return [s.name for s in valve.subscriptions() if CODECS[s.bus].message(s.name).is_extended]


@pytest.mark.parametrize(("n", "name"), [(n, name) for n in VALVE_NUMBERS for name in
                                         j1939_subscriptions(numbered_valve(n))
                                         if message_kind(name) not in OPEN_TO_ANY_SENDER])
def test_every_control_message_the_valve_takes_it_takes_only_from_the_sender_the_dbc_names(n, name):
    """Its commands, joint velocity references and damping gains, on each valve: after a frame from the
    controller, the same message from every other node of the bus (the service tool included, while it has not
    unlocked the valve) and from a stranger, saying something else, leaves what the valve holds as it was."""
    assert_takes_only_from_the_dbc_sender(numbered_valve(n), name)


@pytest.mark.parametrize("n", VALVE_NUMBERS)
def test_a_valve_takes_from_any_sender_only_network_management_and_service_requests(n):
    valve = numbered_valve(n)
    by_name = {s.name: s for s in valve.subscriptions()}
    open_ = {message_kind(name) for name in j1939_subscriptions(valve) if by_name[name].sources is None}
    assert open_ == OPEN_TO_ANY_SENDER


class Wiring(Node):
    """The plant's side of valve 1's connector: its spool and both analog inputs at mid-range (2.5 V)."""

    def __init__(self):
        super().__init__("Plant", CODECS)
        self.every("rig", f"ValveInputs_{VALVE}", lambda now: {"SpoolPosition": 0.0, "AnalogInput1": 2.5,
                                                              "AnalogInput2": 2.5})


@pytest.mark.parametrize("wired", [False, True])
def test_a_valve_whose_inputs_were_never_connected_reports_them_from_its_start(wired):
    """Started without its sensors, the inputs sit at their pull-down (0 V): DM1 names them (FMI 4, voltage below
    normal) once they are overdue (the inputs' stale time), not only after they were once seen; wired, never."""
    commander = Commander(stop_s=0.0)
    valve = ValveNode(CRANE.joint("shoulder"), ValveSettings(VALVE, 0x81), CODECS)
    nodes = [commander, valve, *([Wiring()] if wired else [])]
    LocalRunner(nodes, private_ports(), 0.01, clock_node=Node("RigClock", CODECS)).run_lockstep(0.3)
    reports = [(t, dtcs) for t, source, dtcs in commander.dm1_log if source == 0x81]
    sensor = [t for t, dtcs in reports if dm1.Dtc(dm1.SPN_SENSOR, Fmi.VoltageBelowNormal) in dtcs]
    if wired:
        assert reports and sensor == []
    else:
        stale_s = valve.subscription("rig", f"ValveInputs_{VALVE}").stale_after_s
        assert reports[0][1] == [] and stale_s < sensor[0] <= stale_s + 0.03
