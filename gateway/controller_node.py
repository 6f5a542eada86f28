"""The central controller on the machine bus: decode operator and sensors, run the laws, command valves.

Every 20 ms: supervise (operator input fresh and valid, dead-man pressed,
sensors fresh), ramp the tool-centre velocity, resolve it into joint rates
(the operator's redundancy strategy), share the flow and either close the
joint loops here and send one Auxiliary Valve Command per valve (valves in the
factory program) or send the joint rates as joint velocity references (valves
running the joint velocity program, which close their own loops). Losing the operator or releasing the dead-man ramps
to a stop; stale sensors stop at once (all valves blocked) and raise DM1,
except during the first second when sensors that were never heard from are
still starting up.
"""

from __future__ import annotations

import math

import numpy as np

from cranehil.dbc import dm1
from cranehil.dbc.codec import Codec
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.model.kinematics import forward
from cranehil.model.structure import estimate_hz, load_structure
from cranehil.runtime.diagnostics import Dm1Reporter
from cranehil.runtime.node import Node

from . import redundancy
from .deflection import DeflectionEstimator
from .flow_sharing import sharing_factor
from .gain_schedule import DampingSchedule, FrequencyFilter
from .joint_loop import STATE_BLOCKED, JointLoop
from .setpoint import VelocityRamp

MODE_OFF, MODE_MANUAL, MODE_COORDINATED, MODE_CALIBRATION, MODE_STOPPING, MODE_FAULT = range(6)
OP_COORDINATED = 2
DEADMAN_PRESSED = 1
STARTUP_GRACE_S = 1.0  # sensors not yet heard from are not a fault during start-up
MAX_SHOULDER_RATE = 0.05  # rad/s at full thumbwheel (manual-shoulder strategy)
PROGRAM_JOINT_VELOCITY = 1
REF_HOLD, REF_VELOCITY = 0, 1
FORCE_SCALE_N = 2.0e5  # F_max of the minimum-force objective
LIMIT_MARGINS = {"shoulder": math.radians(5.0), "elbow": math.radians(8.0), "extension": 0.2}
SENSORS = {"slew": "SlewAngle", "shoulder": "ShoulderAngle", "elbow": "ElbowAngle", "extension": "ExtensionLength"}


class ControllerNode(Node):
    period_s = 0.02

    def __init__(self, crane: CraneSpec, codecs: dict[str, Codec], *, max_accel_m_s2: float = 0.25,
                 kp_per_s: float = 1.5, ki_per_s2: float = 0.3):
        super().__init__("Controller", codecs, codecs["machine"].node_addresses["Controller"])
        self.crane = crane
        self.mode = MODE_OFF
        self.ramp = VelocityRamp(max_accel_m_s2)
        self.loops = {j: JointLoop(crane.joint(j), kp_per_s, ki_per_s2) for j in JOINTS}
        self.commands = {j: (0.0, STATE_BLOCKED) for j in JOINTS}
        self.tool_ref: tuple[float, float] | None = None
        self.strategy = redundancy.ELBOW_EXTENSION
        inplane = ("shoulder", "elbow", "extension")
        self.limits = redundancy.Limits(np.array([crane.joint(j).minimum for j in inplane]),
                                        np.array([crane.joint(j).maximum for j in inplane]),
                                        np.array([LIMIT_MARGINS[j] for j in inplane]))
        self.sharing = 1.0
        self._rated = {j: crane.joint(j).rated_flow_m3s for j in JOINTS}
        self.faults = {"stale": False, "operator": False}
        structure = load_structure(crane)
        self.structure = structure
        self.schedule = DampingSchedule(crane.joint("shoulder").rated_flow_m3s)
        self.frequency = FrequencyFilter()
        self.natural_frequency_hz = 0.0
        self._damping_turn = {"shoulder": 0, "elbow": 0}
        self.deflection = DeflectionEstimator(structure.strain_per_torque_um_m_per_n_m, structure.extension_ei_n_m2)
        self.theta_d = 0.0
        self._op = self.subscribe("machine", "OperatorCommand", check_sequence=True)
        self._settings = self.subscribe("machine", "OperatorSettings", check_sequence=True)
        self._strain = self.subscribe("machine", "BeamStrain")
        self._sensors = {j: self.subscribe("machine", msg) for j, msg in SENSORS.items()}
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

    @property
    def joint_velocity_outputs(self) -> bool:
        """True when the valves run the joint velocity program: send them rates, not flows."""
        settings = self._settings.values
        return settings is not None and settings["ValveProgram"] == PROGRAM_JOINT_VELOCITY

    def _command_producer(self, joint: str):
        def produce(now: float) -> dict[str, float] | None:
            if self.joint_velocity_outputs:
                return None
            pct, state = self.commands[joint]
            return {"PortFlowCommand": round(pct / 0.4) * 0.4, "ValveState": state, "FailSafeMode": 0,
                    "PortFlowCommandExt": pct}
        return produce

    def _rate_producer(self, joint: str):
        def produce(now: float) -> dict[str, float] | None:
            if not self.joint_velocity_outputs:
                return None
            rate = self.rates.get(joint, 0.0)
            moving = self.mode in (MODE_COORDINATED, MODE_STOPPING)
            return {"JointVelocityRef": max(-2.0, min(2.0, rate)), "RefMode": REF_VELOCITY if moving else REF_HOLD}
        return produce

    def _measured(self) -> dict[str, float]:
        return {j: sub.values[SENSORS[j]] for j, sub in self._sensors.items()}  # signal named as its message

    def _block_all(self) -> None:
        self.commands = {j: (0.0, STATE_BLOCKED) for j in JOINTS}
        self.rates = {}
        for loop in self.loops.values():
            loop.reference = None
        self.ramp.reset()
        self.tool_ref = None

    def step(self, now: float) -> None:
        self._control(now)
        self.diagnostics.update()

    def _control(self, now: float) -> None:
        stale = [sub for sub in self._sensors.values() if sub.is_stale(now)]
        starting = now < STARTUP_GRACE_S and all(sub.rx_time is None for sub in stale)
        self.faults["stale"] = bool(stale) and not starting
        if stale:
            self.mode = MODE_OFF if starting else MODE_FAULT
            self._block_all()
            return
        op = self._op.values
        operator_ok = op is not None and not self._op.is_stale(now)
        self.faults["operator"] = not operator_ok and self.mode in (MODE_COORDINATED, MODE_STOPPING)
        engaged = operator_ok and op["Mode"] == OP_COORDINATED and op["DeadMan"] == DEADMAN_PRESSED
        target = (op["ToolVelocityX"], op["ToolVelocityY"]) if engaged else (0.0, 0.0)
        if engaged:
            self.mode = MODE_COORDINATED
        elif self.mode in (MODE_COORDINATED, MODE_STOPPING, MODE_FAULT):
            self.mode = MODE_STOPPING if not self.ramp.stopped else MODE_OFF
        if self.mode == MODE_OFF:
            self._block_all()
            return
        q = self._measured()
        settings = self._settings.values
        load = settings["LoadMass"] if settings is not None else 0.0
        f1 = estimate_hz(self.crane, self.structure, q["shoulder"], q["elbow"], q["extension"], load)[0]
        self.natural_frequency_hz = self.frequency.update(f1, self.period_s)
        if settings is not None and settings["DeflectionCompensation"] == 1 and not self._strain.is_stale(now):
            # control the virtual elbow angle: where the bent beam really points
            self.theta_d = self.deflection.update(self._strain.values["BeamStrain"], q["extension"], self.period_s)
            q["elbow"] += self.theta_d
        vx, vy = self.ramp.update(*target, self.period_s)
        strategy = int(settings["Strategy"]) if settings is not None else redundancy.ELBOW_EXTENSION
        self.strategy = strategy if strategy <= redundancy.MIN_FORCE else redundancy.ELBOW_EXTENSION
        qv = np.array([q["shoulder"], q["elbow"], q["extension"]])
        thumb = op["ShoulderThumbwheel"] / 100.0 * MAX_SHOULDER_RATE if engaged else 0.0
        solved = redundancy.resolve(self.strategy, self.crane.l1_m, qv, np.array([vx, vy]), self.limits,
                                    shoulder_rate=thumb, gains=self._gains(qv),
                                    forces=lambda x: self._static_forces(x, load), force_max=FORCE_SCALE_N)
        rates = {"shoulder": float(solved[0]), "elbow": float(solved[1]), "extension": float(solved[2]),
                 "slew": 0.0}
        demands = {j: self.loops[j].flow_demand(rates[j], q[j]) for j in JOINTS}
        self.sharing = sharing_factor(demands, self._rated, self.crane.pump_flow_m3s)
        if self.sharing < 1.0:
            rates = {j: r * self.sharing for j, r in rates.items()}
            vx, vy = vx * self.sharing, vy * self.sharing
        if self.tool_ref is None:
            self.tool_ref = forward(self.crane.l1_m, q["shoulder"], q["elbow"], q["extension"])
        self.tool_ref = (self.tool_ref[0] + vx * self.period_s, self.tool_ref[1] + vy * self.period_s)
        self.rates = rates
        self.commands = {j: self.loops[j].update(rates[j], q[j], self.period_s) for j in JOINTS}

    def _status(self, now: float) -> dict[str, float]:
        return {"Mode": self.mode, "ActiveStrategy": self.strategy, "FlowSharingFactor": self.sharing,
                "DeflectionEstimate": max(-1.0, min(1.0, self.theta_d)),
                "NaturalFrequency": min(self.natural_frequency_hz, 5.0),
                "FaultSensorStale": int(self.faults["stale"]), "FaultSensorImplausible": 0, "FaultValve": 0,
                "FaultOperatorLost": int(self.faults["operator"]), "FlowLimited": int(self.sharing < 1.0)}

    def _gains(self, q: np.ndarray) -> np.ndarray:
        return np.array([self.crane.joint(j).geometry.gain(x) for j, x in zip(("shoulder", "elbow", "extension"), q,
                                                                              strict=True)])

    def _static_forces(self, q: np.ndarray, load_kg: float) -> np.ndarray:
        """Cylinder forces (N) that hold the crane at q: the minimum-force strategy's model."""
        s = self.structure
        t_a, t_b = s.gravity_torques(self.crane.l1_m, q[2], q[0], q[1], load_kg)
        k = self._gains(q)
        axial = (s.extension_moving_mass_kg + s.tool_mass_kg + load_kg) * 9.81 * math.sin(q[0] + q[1])
        return np.array([t_a / k[0], t_b / k[1], axial])

    def _damping_producer(self, joint: str):
        """Scheduled damping for one valve, the two directions in turn; nothing unless scheduling is on."""
        def produce(now: float) -> dict[str, float] | None:
            settings = self._settings.values
            if settings is None or settings["GainScheduling"] != 1 or not self.natural_frequency_hz:
                return None
            direction = self._damping_turn[joint] = 1 - self._damping_turn[joint]
            f = self.natural_frequency_hz
            if joint == "shoulder":  # extending the shoulder cylinder raises, retracting lowers
                gain, tau = self.schedule.shoulder(f, raising=direction == 0)
            else:
                gain, tau = self.schedule.elbow_gains(f)
            return {"Direction": direction, "DampGain": gain, "DampTau": tau}
        return produce

    def _reference(self, now: float) -> dict[str, float]:
        x, y = self.tool_ref or (0.0, 0.0)
        return {"ToolRefX": x, "ToolRefY": y, "ToolVelRefX": self.ramp.vx, "ToolVelRefY": self.ramp.vy}

    def dtcs(self) -> list[dm1.Dtc]:
        dtcs = []
        if self.faults["stale"]:
            dtcs.append(dm1.Dtc(dm1.SPN_SENSOR, dm1.FMI_UPDATE_RATE))
        if self.faults["operator"]:
            dtcs.append(dm1.Dtc(dm1.SPN_OPERATOR_INPUT, dm1.FMI_UPDATE_RATE))
        return dtcs
