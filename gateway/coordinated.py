"""The coordinated law: the operator's tool-centre velocity into joint rates and valve commands, one cycle a step.

Each step: with deflection compensation, the virtual elbow angle from the
strain gauge (where the bent beam really points); ramp the tool-centre
velocity (one ramp time to start and to stop, the acceleration capped);
ramp the slew rate; resolve the in-plane velocity into shoulder, elbow and
extension rates by the operator's redundancy strategy (the two-link solution
when the extension is locked); share the pump's flow among the joints
(Münzer app. E) and scale the rates and the tool-centre velocity together;
integrate the tool-centre reference; close each joint's loop into a port
flow command. Plain state over decoded values, no I/O: the controller node
gathers the inputs and sends what comes out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranehil.dbc.vocabulary import Strategy
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.model.kinematics import forward

from . import redundancy
from .deflection import DeflectionEstimator
from .flow_sharing import sharing_factor
from .joint_loop import JointLoop
from .setpoint import VelocityRamp

MAX_SLEW_ACCEL = 0.2  # rad/s², the slew rate's ramp in coordinated mode
FORCE_SCALE_N = 2.0e5  # F_max of the minimum-force objective
LIMIT_MARGINS = {"shoulder": math.radians(5.0), "elbow": math.radians(8.0), "extension": 0.2}
IN_PLANE = ("shoulder", "elbow", "extension")


@dataclass(frozen=True)
class CoordinatedInputs:
    """One cycle's inputs: `q` the measured joints (rad, m), `target` the tool-centre velocity asked (m/s; zero
    while ramping down), `slew_target` (rad/s), `shoulder_rate` from the thumbwheel (rad/s), `strain` the beam
    strain (µm/m) when compensating on a fresh strain gauge, else None, `ramp_time_s` from the natural
    frequency."""

    q: dict[str, float]
    target: tuple[float, float]
    slew_target: float
    shoulder_rate: float
    strategy: Strategy
    strain: float | None
    load_kg: float
    ramp_time_s: float


class CoordinatedLaw:
    def __init__(self, crane: CraneSpec, period_s: float, loops: dict[str, JointLoop], *, max_accel_m_s2: float,
                 flow_sharing: bool = True):
        """`loops` are the controller's joint loops (their gains scheduled by the node); `flow_sharing=False`
        leaves the pump's saturation to decide (Münzer app. E's comparison only)."""
        self.crane = crane
        self.structure = crane.structure
        self.period_s = period_s
        self.loops = loops
        self.max_accel_m_s2 = max_accel_m_s2  # the cap; the ramp rule usually asks for less
        self.flow_sharing = flow_sharing
        self.ramp = VelocityRamp(period_s)
        self.slew_rate = 0.0
        self.motion_speed = 0.0  # m/s
        self.strategy = Strategy.ElbowExtension
        self.limits = redundancy.Limits(np.array([crane.joint(j).minimum for j in IN_PLANE]),
                                        np.array([crane.joint(j).maximum for j in IN_PLANE]),
                                        np.array([LIMIT_MARGINS[j] for j in IN_PLANE]))
        self.sharing = 1.0
        self._rated = {j: crane.joint(j).rated_flow_m3s for j in JOINTS}
        self.deflection = DeflectionEstimator(self.structure.strain_per_torque_um_m_per_n_m,
                                              self.structure.extension_ei_n_m2)
        self.theta_d = 0.0   # the beam's deflection at the tip, rad
        self.tool_ref: tuple[float, float] | None = None

    @property
    def at_rest(self) -> bool:
        """The tool-centre and slew ramps have come to rest."""
        return self.ramp.stopped and self.slew_rate == 0.0

    def reset(self) -> None:
        """Everything blocked: the ramps at rest, no tool-centre reference."""
        self.ramp.reset()
        self.slew_rate = 0.0
        self.motion_speed = 0.0
        self.tool_ref = None

    def step(self, inputs: CoordinatedInputs) -> tuple[dict[str, float], dict[str, tuple[float, int]]]:
        """The joint rates (rad/s, m/s) and each valve's (port flow %, `ValveState`) for this cycle."""
        q = dict(inputs.q)
        if inputs.strain is not None:   # control the virtual elbow angle: where the bent beam really points
            self.theta_d = self.deflection.update(inputs.strain, q["extension"], self.period_s)
            q["elbow"] += self.theta_d
        vx, vy = self._ramped(inputs)
        self.strategy = inputs.strategy
        rates = self._resolved(q, vx, vy, inputs)
        demands = {j: self.loops[j].flow_demand(rates[j], q[j]) for j in JOINTS}
        feedback = {j: self.loops[j].feedback_flow(q[j], self.period_s) for j in JOINTS}
        self.sharing = sharing_factor(demands, self._rated, self.crane.pump_flow_m3s, feedback) \
            if self.flow_sharing else 1.0
        if self.sharing < 1.0:
            rates = {j: r * self.sharing for j, r in rates.items()}
            vx, vy = vx * self.sharing, vy * self.sharing
        if self.tool_ref is None:
            self.tool_ref = forward(self.crane.l1_m, q["shoulder"], q["elbow"], q["extension"])
        self.tool_ref = (self.tool_ref[0] + vx * self.period_s, self.tool_ref[1] + vy * self.period_s)
        return rates, {j: self.loops[j].update(rates[j], q[j], self.period_s) for j in JOINTS}

    def _ramped(self, inputs: CoordinatedInputs) -> tuple[float, float]:
        """The tool-centre velocity ramped (m/s), and the slew rate ramped: the motion's speed is the fastest
        asked for since the crane was last at rest, so starting and stopping each take one ramp time."""
        speed = math.hypot(*inputs.target)
        self.motion_speed = max(self.motion_speed, speed) if not self.ramp.stopped or speed > 0 else 0.0
        vx, vy = self.ramp.update(*inputs.target, max(inputs.ramp_time_s, self.motion_speed / self.max_accel_m_s2))
        step = MAX_SLEW_ACCEL * self.period_s
        self.slew_rate += min(max(inputs.slew_target - self.slew_rate, -step), step)
        return vx, vy

    def _resolved(self, q: dict[str, float], vx: float, vy: float, inputs: CoordinatedInputs) -> dict[str, float]:
        """The joint rates of the in-plane velocity by the strategy, and the slew's."""
        qv = np.array([q["shoulder"], q["elbow"], q["extension"]])
        if self.crane.joint("extension").locked:
            solved = redundancy.two_link(self.crane.l1_m, qv, np.array([vx, vy]))
        else:
            gains = self._gains(qv) if inputs.strategy in redundancy.USES_CYLINDER_GAINS else None
            solved = redundancy.resolve(inputs.strategy, self.crane.l1_m, qv, np.array([vx, vy]), self.limits,
                                        shoulder_rate=inputs.shoulder_rate, gains=gains,
                                        forces=lambda x: self._static_forces(x, inputs.load_kg),
                                        force_max=FORCE_SCALE_N)
        return {"shoulder": float(solved[0]), "elbow": float(solved[1]), "extension": float(solved[2]),
                "slew": self.slew_rate}

    def _gains(self, q: np.ndarray) -> np.ndarray:
        return np.array([self.crane.joint(j).geometry.gain(x) for j, x in zip(IN_PLANE, q, strict=True)])

    def _static_forces(self, q: np.ndarray, load_kg: float) -> np.ndarray:
        """Cylinder forces (N) that hold the crane at q: the minimum-force strategy's model."""
        s = self.structure
        t_a, t_b = s.gravity_torques(self.crane.l1_m, q[2], q[0], q[1], load_kg)
        k = self._gains(q)
        axial = (s.extension_moving_mass_kg + s.tool_mass_kg + load_kg) * 9.81 * math.sin(q[0] + q[1])
        return np.array([t_a / k[0], t_b / k[1], axial])
