"""The central controller on the machine bus: decode operator and sensors, run the laws, command valves.

Every 20 ms: supervise (operator input fresh and valid; sensors fresh, the
strain gauge too while deflection compensation is on, plausible and agreeing
with the valves' analog inputs of the same joints; the cylinders' hoses
whole; valves healthy), step the mode machine (off, manual, coordinated,
calibration, stopping, fault; see `modes`), then run the active law. Coordinated:
ramp the tool-centre velocity (the ramp time follows t_r ≥ 6/ω_n with the live
natural-frequency estimate), resolve it into joint rates (the operator's
redundancy strategy), share the flow. Manual: the levers, ramped the same way,
drive one valve each. Either close the joint loops here and send one
Auxiliary Valve Command per valve (valves in the factory program) or send the
joint rates as joint velocity references (valves running the joint velocity
program, which close their own loops). Losing the operator or releasing the
dead-man ramps to a stop; a fault (stale or implausible sensors, a faulted or
lost valve) blocks every valve at once (their damping gains sent as zero, so
they hold still) and raises DM1, except that during the
first second sensors and valves never heard from, and valves that report
faults (their inputs not yet seen), are still starting up: blocked, no fault. In
calibration mode the controller sends the valves no commands (only zero
damping gains) and leaves them to the calibration tool.
"""

from __future__ import annotations

from cranehil.dbc import dm1
from cranehil.dbc.codec import Codec
from cranehil.dbc.vocabulary import (
    JOINT_LEVERS,
    JOINT_PRESSURES,
    JOINT_SENSORS,
    ControllerMode,
    DampingDirection,
    DeadMan,
    FailSafeMode,
    Fmi,
    OnOff,
    ProgramChoice,
    RefMode,
    Strategy,
    ValveState,
    signal_range,
)
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.model.structure import chamber_volumes, estimate_hz
from cranehil.runtime.diagnostics import Dm1Reporter, network_dtcs
from cranehil.runtime.node import Node, Subscription

from . import modes
from .coordinated import CoordinatedInputs, CoordinatedLaw
from .gain_schedule import DampingSchedule, FrequencyFilter, pressure_loop_cap
from .joint_loop import KI_PER_S2, KP_PER_S, KP_PER_S_PER_HZ, JointLoop, position_gains
from .manual import LeverRamp, lever_rate
from .setpoint import MAX_ACCEL_M_S2, ramp_time_s
from .supervisor import Faults, Supervisor

HOLDING_MODES = (ControllerMode.Off, ControllerMode.Fault, ControllerMode.Calibration)   # every valve blocked
ZERO_GAIN_TAU_S = 0.1   # the damping filter's time constant sent with a zero gain (any would do)
MAX_SHOULDER_RATE = 0.05  # rad/s at full thumbwheel (manual-shoulder strategy)
ESTIMATE_EVERY = 5  # cycles between natural-frequency estimates (100 ms; the schedule's filter is ≥ 5 periods)


class ControllerNode(Node):
    period_s = 0.02

    def __init__(self, crane: CraneSpec, codecs: dict[str, Codec], *, max_accel_m_s2: float = MAX_ACCEL_M_S2,
                 kp_per_s: float = KP_PER_S, ki_per_s2: float = KI_PER_S2,
                 kp_per_s_per_hz: float = KP_PER_S_PER_HZ, flow_sharing: bool = True, frequency_scale: float = 1.0):
        """`flow_sharing=False` leaves the pump's saturation to decide (Münzer app. E's comparison only);
        `frequency_scale` is what identification found the crane's natural frequency to be against the data
        sheet's estimate (`cranehil identify --write-model`)."""
        super().__init__("Controller", codecs, codecs["machine"].node_addresses["Controller"])
        self.crane = crane
        self.modes = modes.ModeMachine()
        self.frequency_scale = frequency_scale
        self.levers = LeverRamp(JOINTS)
        self.ramp_time_s = 0.0
        self._cycle = 0
        self.loops = {j: JointLoop(crane.joint(j), kp_per_s, ki_per_s2) for j in JOINTS}
        self.position_gains = (kp_per_s, ki_per_s2, kp_per_s_per_hz)   # scheduled on the natural frequency
        self.law = CoordinatedLaw(crane, self.period_s, self.loops, max_accel_m_s2=max_accel_m_s2,
                                  flow_sharing=flow_sharing)
        self.commands = {j: (0.0, ValveState.Blocked) for j in JOINTS}
        self.faults = Faults()   # what the supervisor found at the last cycle
        structure = crane.structure
        self.structure = structure
        self.schedule = DampingSchedule(crane.joint("shoulder").rated_flow_m3s)
        shoulder = crane.joint("shoulder")
        half = 0.5 * shoulder.rated_flow_m3s   # the slopes at half the rated flow, by damping direction
        self._shoulder_slope = {DampingDirection.Extend: shoulder.flow.slope(half),   # extending raises
                                DampingDirection.Retract: shoulder.flow.slope(-half)}
        self._valve_bandwidth_rad_s = crane.valve_dynamics.natural_frequency_rad_s
        self._shoulder_angle = 0.0
        self.frequency = FrequencyFilter()
        self.natural_frequency_hz = 0.0
        self._damping_turn = dict.fromkeys(("shoulder", "elbow"), DampingDirection.Extend)   # the last one sent
        machine = codecs["machine"]
        self._deflection_range = signal_range(machine, "ControllerStatus", "DeflectionEstimate")   # rad
        self._frequency_max_hz = signal_range(machine, "ControllerStatus", "NaturalFrequency").maximum
        self._op = self._from_sender("OperatorCommand", check_sequence=True)
        self._levers = self._from_sender("OperatorLevers", check_sequence=True)
        self._settings = self._from_sender("OperatorSettings", check_sequence=True)
        self._strain = self._from_sender("BeamStrain")
        self._sensors = {j: self._from_sender(msg) for j, msg in JOINT_SENSORS.items()}
        self.supervisor = Supervisor(crane, operator=self._op, sensors=self._sensors, strain=self._strain, valves={
            j: self._from_sender(f"ValveStatus_{crane.joint(j).valve_number}") for j in JOINTS})
        for j in JOINTS:
            self._from_sender(f"ValveAnalogInputs_{crane.joint(j).valve_number}",
                              handler=lambda d, now, j=j: self.supervisor.cross_check(j, d.values, now))
        for j, message in JOINT_PRESSURES.items():
            self._from_sender(message, handler=lambda d, now, j=j: self.supervisor.hose_check(j, d.values, now))
        self.rates: dict[str, float] = {}
        for j in JOINTS:
            n = crane.joint(j).valve_number
            self.every("machine", f"AuxValveCommand_{n}", self._command_producer(j))
            self.every("machine", f"JointVelocityReference_{n}", self._rate_producer(j))
        for joint in ("shoulder", "elbow"):
            self.every("machine", f"ValveDamping_{crane.joint(joint).valve_number}", self._damping_producer(joint))
        self.every("machine", "ControllerStatus", self._status)
        self.every("machine", "ControllerReference", self._reference)
        self.diagnostics = Dm1Reporter(self, self.dtcs)

    def _from_sender(self, name: str, **kwargs) -> Subscription:
        """A machine-bus subscription that takes `name` only from the node the DBC has sending it (the
        sensors, valves and operator by their addresses): another sender's frames are foreign."""
        return self.subscribe("machine", name, sources=self.dbc_senders("machine", name), **kwargs)

    @property
    def mode(self) -> int:
        """The `ControllerMode`."""
        return self.modes.mode

    @property
    def joint_velocity_outputs(self) -> bool:
        """True when the valves run the joint velocity program: send them rates, not flows."""
        settings = self._settings.values
        return settings is not None and settings["ValveProgram"] == ProgramChoice.JointVelocity

    def _command_producer(self, joint: str):
        def produce(now: float) -> dict[str, float] | None:
            if self.joint_velocity_outputs or self.mode == ControllerMode.Calibration:
                return None
            pct, state = self.commands[joint]   # the coarse and the fine port flow: the codec rounds each
            return {"PortFlowCommand": pct, "ValveState": state, "FailSafeMode": FailSafeMode.Block,
                    "PortFlowCommandExt": pct}
        return produce

    def _rate_producer(self, joint: str):
        lo, hi = signal_range(self.codecs["machine"], f"JointVelocityReference_{self.crane.joint(joint).valve_number}",
                              "JointVelocityRef")   # rad/s, m/s

        def produce(now: float) -> dict[str, float] | None:
            if not self.joint_velocity_outputs or self.mode == ControllerMode.Calibration:
                return None
            rate = self.rates.get(joint, 0.0)
            return {"JointVelocityRef": max(lo, min(hi, rate)),
                    "RefMode": RefMode.Velocity if self.modes.moving else RefMode.Hold}
        return produce

    def _measured(self) -> dict[str, float]:
        return {j: sub.values[JOINT_SENSORS[j]] for j, sub in self._sensors.items()}  # signal named as its message

    def _block_all(self) -> None:
        self.commands = {j: (0.0, ValveState.Blocked) for j in JOINTS}
        self.rates = {}
        for loop in self.loops.values():
            loop.reference = None
        self.law.reset()
        self.levers.reset()

    def step(self, now: float) -> None:
        self._control(now)
        self.diagnostics.update()

    @property
    def _compensating(self) -> bool:
        """Deflection compensation on: the strain gauge is relied on like a joint sensor."""
        settings = self._settings.values
        return settings is not None and settings["DeflectionCompensation"] == OnOff.On

    def _control(self, now: float) -> None:
        self.faults = self.supervisor.update(now, compensating=self._compensating,
                                             calibrating=self.mode == ControllerMode.Calibration,
                                             moving=self.modes.moving, bus_error=self.bus_errors.get("machine"))
        op = self._op.values
        operator_ok = self.supervisor.operator_ok(now)
        at_rest = self.law.at_rest and self.levers.at_rest
        mode = self.modes.update(modes.ModeInputs(
            requested=int(op["Mode"]) if operator_ok else None,
            deadman=operator_ok and op["DeadMan"] == DeadMan.Pressed, fault=self.faults.blocking,
            at_rest=at_rest))
        if self.faults.starting_up or mode in (ControllerMode.Off, ControllerMode.Fault, ControllerMode.Calibration):
            self._block_all()
            return
        q = self._measured()
        self._shoulder_angle = q["shoulder"]
        settings = self._settings.values
        load = settings["LoadMass"] if settings is not None else 0.0
        self._cycle += 1
        if self._cycle % ESTIMATE_EVERY == 1 or not self.natural_frequency_hz:  # the filter is seconds slow
            f1 = self.frequency_scale * estimate_hz(self.crane, self.structure, q["shoulder"], q["elbow"],
                                                    q["extension"], load)[0]
            self.natural_frequency_hz = self.frequency.update(f1, ESTIMATE_EVERY * self.period_s)
            kp, ki = position_gains(self.natural_frequency_hz, *self.position_gains)
            for loop in self.loops.values():
                loop.kp_per_s, loop.ki_per_s2 = kp, ki
        self.ramp_time_s = ramp_time_s(self.natural_frequency_hz)
        if self.modes.motion == ControllerMode.Manual:
            self._manual(q, mode == ControllerMode.Manual)
        else:
            self._coordinated(q, op if mode == ControllerMode.Coordinated else None, settings, load, now)

    def _manual(self, q: dict[str, float], engaged: bool) -> None:
        levers = self._levers.values if engaged and self._levers.values is not None else {}
        targets = {j: levers[JOINT_LEVERS[j]] / 100.0 for j in JOINTS} if levers else {}
        fractions = self.levers.update(targets, self.period_s, self.ramp_time_s)
        self.law.sharing = 1.0
        self.rates = {j: lever_rate(self.crane.joint(j), f, q[j]) for j, f in fractions.items()}
        self.commands = {j: (abs(f) * 100.0, ValveState.Extend if f > 0 else ValveState.Retract) if f
                         else (0.0, ValveState.Blocked) for j, f in fractions.items()}
        for loop in self.loops.values():  # coordinated motion starts from where the levers left the joints
            loop.reference = None

    def _coordinated(self, q: dict[str, float], op: dict[str, float] | None, settings: dict[str, float] | None,
                     load: float, now: float) -> None:
        """`op` is the operator's command while coordinated motion is engaged, None while ramping it down."""
        try:
            strategy = Strategy(int(settings["Strategy"])) if settings is not None else Strategy.ElbowExtension
        except ValueError:   # a strategy the DBC does not name
            strategy = Strategy.ElbowExtension
        fresh_strain = self._compensating and not self._strain.is_stale(now)
        self.rates, self.commands = self.law.step(CoordinatedInputs(
            q, (op["ToolVelocityX"], op["ToolVelocityY"]) if op is not None else (0.0, 0.0),
            op["SlewRate"] if op is not None else 0.0,
            op["ShoulderThumbwheel"] / 100.0 * MAX_SHOULDER_RATE if op is not None else 0.0, strategy,
            self._strain.values["BeamStrain"] if fresh_strain else None, load, self.ramp_time_s))

    def _status(self, now: float) -> dict[str, float]:
        law = self.law
        return {"Mode": self.mode, "ActiveStrategy": law.strategy, "FlowSharingFactor": law.sharing,
                "DeflectionEstimate": max(self._deflection_range.minimum,
                                          min(self._deflection_range.maximum, law.theta_d)),
                "NaturalFrequency": min(self.natural_frequency_hz, self._frequency_max_hz),
                "FaultSensorStale": int(self.faults.stale), "FaultSensorImplausible": int(self.faults.implausible),
                "FaultValve": int(self.faults.valve), "FaultOperatorLost": int(self.faults.operator),
                "FaultHydraulic": int(self.faults.hydraulic),
                "FlowLimited": int(law.sharing < 1.0)}

    def _damping_producer(self, joint: str):
        """Scheduled damping for one valve, the two directions in turn; nothing unless scheduling is on."""
        def produce(now: float) -> dict[str, float] | None:
            settings = self._settings.values
            if settings is None or settings["GainScheduling"] != OnOff.On or not self.natural_frequency_hz:
                return None
            last = self._damping_turn[joint]
            direction = DampingDirection.Extend if last == DampingDirection.Retract else DampingDirection.Retract
            self._damping_turn[joint] = direction
            if self.mode in HOLDING_MODES:   # everything blocked: the valves must not damp (move) at rest either
                return {"Direction": direction, "DampGain": 0.0, "DampTau": ZERO_GAIN_TAU_S}
            f = self.natural_frequency_hz
            if joint == "shoulder":  # extending the shoulder cylinder raises, retracting lowers
                piston_m3 = chamber_volumes(self.crane, self.structure, "shoulder", self._shoulder_angle)[0]
                cap = pressure_loop_cap(self._valve_bandwidth_rad_s, self._shoulder_slope[direction],
                                        piston_m3 / self.structure.bulk_modulus_pa)
                gain, tau = self.schedule.shoulder(f, raising=direction == DampingDirection.Extend, cap=cap)
            else:
                gain, tau = self.schedule.elbow_gains(f)
            return {"Direction": direction, "DampGain": gain, "DampTau": tau}
        return produce

    def _reference(self, now: float) -> dict[str, float]:
        x, y = self.law.tool_ref or (0.0, 0.0)
        return {"ToolRefX": x, "ToolRefY": y, "ToolVelRefX": self.law.ramp.vx, "ToolVelRefY": self.law.ramp.vy}

    def dtcs(self) -> list[dm1.Dtc]:
        dtcs = self.faults.dtcs()
        if self.foreign_recently(self.now):
            dtcs.append(dm1.Dtc(dm1.SPN_FOREIGN_SENDER, Fmi.NetworkDataError))
        dtcs += network_dtcs(self)
        return dtcs
