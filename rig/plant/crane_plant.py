"""The crane plant as an object: static start, spool references in, state advanced, measurements out.

Wraps the compiled dynamics: holds the state vector and the spool references'
electrical delay line, starts in static equilibrium at given joint-sensor
readings (the cylinders' pressures hold the load, the beams hang deflected),
and reports what sensors and the lab's instruments would see: the joint
angles at the joints (without the beams' deflection), the extension, the
strain on the fixed extension segment (∝ beam torque), the cylinder
pressures, the true tool centre (and a hanging payload) and the pump's energy.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from cranehil.model.crane import JOINTS, CraneSpec

from . import dynamics
from .dynamics.elements import cylinder_length_gain
from .physics import G, PlantPhysics, load_physics, set_payload

_INDEX = {j: i for i, j in enumerate(JOINTS)}
STANDBY_PRESSURE_PA = 15e5  # the unloaded chamber starts with a little pressure, as a closed-centre valve leaves it


class CranePlant:
    def __init__(self, crane: CraneSpec, load_kg: float = 0.0, *, physics: PlantPhysics | None = None,
                 dt_s: float = 2e-4, tick_s: float = 0.01, rope_m: float = 0.0):
        """`load_kg` rigid at the tool centre, or hanging on a rope `rope_m` (m) long when that is above 0."""
        self.crane = crane
        self.physics = physics or load_physics(crane)
        set_payload(self.physics.scalars, self.physics.structure.tool_mass_kg, load_kg, rope_m,
                    self.physics.rope_ea_n)
        self.dt_s = dt_s
        self.tick_s = tick_s
        self.x = np.zeros(dynamics.N_STATE)
        self.aux = np.zeros(dynamics.N_AUX)
        self._u = np.zeros(4)
        n_delay = round(self.physics.delay_s / tick_s)
        self._delay: deque[np.ndarray] = deque([np.zeros(4)] * n_delay, maxlen=n_delay + 1)

    @property
    def load_kg(self) -> float:
        """The payload, rigid or hanging, without the tool."""
        sc = self.physics.scalars
        return float(sc[dynamics.LOAD] + sc[dynamics.M_PAYLOAD] - self.physics.structure.tool_mass_kg)

    # -- start -------------------------------------------------------------------

    def reset(self, joints: dict[str, float]) -> None:
        """Static equilibrium with the joints (as their sensors would read them) at `joints`."""
        for name in JOINTS:
            spec = self.crane.joint(name)
            if not spec.minimum <= joints[name] <= spec.maximum:
                raise ValueError(f"plant start: {name} at {joints[name]:.4f} outside its end stops "
                                 f"[{spec.minimum:.4f}, {spec.maximum:.4f}]")
        p = self.physics
        x = np.zeros(dynamics.N_STATE)
        x[dynamics.SLEW], x[dynamics.EXT] = joints["slew"], joints["extension"]
        theta_c = {"shoulder": joints["shoulder"], "elbow": joints["elbow"]}
        x[dynamics.ALPHA], x[dynamics.BETA] = theta_c["shoulder"], theta_c["elbow"]
        sc, l1, l2 = p.scalars, self.crane.l1_m, joints["extension"]
        for _ in range(20):  # the deflection changes the gravity torques a little: iterate to the fixed point
            g_a, g_b = p.structure.gravity_torques(l1, l2, x[dynamics.ALPHA], x[dynamics.BETA], self.load_kg, G)
            # link angle = sensor angle − F·K_g/K_s, with F·K_g = the gravity torque
            x[dynamics.ALPHA] = theta_c["shoulder"] - g_a / p.structure.shoulder_stiffness_n_m_per_rad
            x[dynamics.BETA] = theta_c["elbow"] - g_b / p.structure.extension_stiffness(l2)
        for j, torque in ((1, g_a), (2, g_b)):
            _, kg = cylinder_length_gain(p.geo, j, theta_c[JOINTS[j]])
            self._hold(x, j, torque / kg)
        tip_kg = sc[dynamics.LOAD] + sc[dynamics.M_PAYLOAD]
        self._hold(x, 3, (sc[dynamics.M_EXT] + tip_kg) * G * math.sin(x[dynamics.ALPHA] + x[dynamics.BETA]))
        if sc[dynamics.M_PAYLOAD] > 0:  # hanging still, the rope stretched by the payload's weight
            tip_x, tip_y = self._tip(x)
            x[dynamics.PAY_X] = tip_x
            x[dynamics.PAY_Y] = tip_y - sc[dynamics.ROPE_L] - sc[dynamics.M_PAYLOAD] * G / sc[dynamics.ROPE_K]
        x[dynamics.PRESSURE], x[dynamics.PRESSURE + 1] = STANDBY_PRESSURE_PA, STANDBY_PRESSURE_PA
        self.x = x
        self._delay = deque([np.zeros(4)] * (self._delay.maxlen - 1), maxlen=self._delay.maxlen)
        dynamics.derivatives(self.x, p.scalars, p.geo, p.hyd, p.flow, p.lim, np.zeros(4), np.zeros(dynamics.N_STATE),
                             self.aux, np.zeros((dynamics.N_WORK, 4)))

    def _hold(self, x: np.ndarray, j: int, force_n: float) -> None:
        """Chamber pressures that give `force_n` (+ pushing), the unloaded side at the standby pressure."""
        hyd = self.physics.hyd
        a_piston, a_annulus = hyd[j, dynamics.HYD_PISTON_AREA], hyd[j, dynamics.HYD_ANNULUS_AREA]
        p0 = STANDBY_PRESSURE_PA
        if force_n >= a_piston * p0 - a_annulus * p0:
            x[dynamics.PRESSURE + 2 * j], x[dynamics.PRESSURE + 2 * j + 1] = (force_n + a_annulus * p0) / a_piston, p0
        else:  # the load pulls: the rod side carries it
            x[dynamics.PRESSURE + 2 * j], x[dynamics.PRESSURE + 2 * j + 1] = p0, (a_piston * p0 - force_n) / a_annulus

    # -- run ---------------------------------------------------------------------

    def advance(self, spool_refs: dict[str, float], duration_s: float | None = None) -> None:
        """One rig tick: the references go into the delay line, the oldest one drives the spools."""
        self._delay.append(np.array([min(max(spool_refs.get(j, 0.0), -1.0), 1.0) for j in JOINTS]))
        self._u[:] = self._delay.popleft() if len(self._delay) > 1 else self._delay[-1]
        steps = max(1, round((duration_s or self.tick_s) / self.dt_s))
        p = self.physics
        dynamics.advance(self.x, p.scalars, p.geo, p.hyd, p.flow, p.lim, self._u, self.dt_s, steps, self.aux)

    # -- what can be measured --------------------------------------------------------

    def joint_sensors(self) -> dict[str, float]:
        """True joint coordinates at the joints (what ideal angle and length sensors read)."""
        return {"slew": float(self.x[dynamics.SLEW]), "shoulder": float(self.aux[dynamics.AUX_THETA_C_SHOULDER]),
                "elbow": float(self.aux[dynamics.AUX_THETA_C_ELBOW]), "extension": float(self.x[dynamics.EXT])}

    def _tip(self, x: np.ndarray) -> tuple[float, float]:
        a, b, l2 = x[dynamics.ALPHA], x[dynamics.BETA], x[dynamics.EXT]
        l1 = self.crane.l1_m
        return float(l1 * math.cos(a) + l2 * math.cos(a + b)), float(l1 * math.sin(a) + l2 * math.sin(a + b))

    def tool_centre(self) -> tuple[float, float]:
        """The beam tip (m, radius and height from the shoulder pivot), deflection included."""
        return self._tip(self.x)

    def payload(self) -> tuple[float, float]:
        """Where the load is (m): on a rope, the hanging payload; otherwise the tool centre."""
        if self.physics.scalars[dynamics.M_PAYLOAD] > 0:
            return float(self.x[dynamics.PAY_X]), float(self.x[dynamics.PAY_Y])
        return self.tool_centre()

    def elbow_torque(self) -> float:
        """Torque carried by the extension beam at the elbow (N m), what the strain gauge measures."""
        return float(self.aux[dynamics.AUX_TORQUE_ELBOW])

    def strain(self) -> float:
        """Strain on the fixed extension segment (µm/m), proportional to the beam torque."""
        return self.physics.structure.strain_per_torque_um_m_per_n_m * self.elbow_torque()

    def deflection(self) -> float:
        """Elbow deflection angle θ_d = link angle − joint angle (rad)."""
        return float(self.x[dynamics.BETA] - self.aux[dynamics.AUX_THETA_C_ELBOW])

    def shoulder_deflection(self) -> float:
        """Shoulder deflection angle = link angle − joint angle (rad): the base beam's spring."""
        return float(self.x[dynamics.ALPHA] - self.aux[dynamics.AUX_THETA_C_SHOULDER])

    def pressures(self, joint: str) -> tuple[float, float]:
        """(piston side, rod side) pressure of a joint's cylinder (Pa)."""
        j = _INDEX[joint]
        return float(self.x[dynamics.PRESSURE + 2 * j]), float(self.x[dynamics.PRESSURE + 2 * j + 1])

    def burst_ports(self, joint: str) -> tuple[bool, bool]:
        """Whether the hose to port A, and to port B, of `joint` has burst."""
        row = self.physics.hyd[JOINTS.index(joint)]
        return bool(row[dynamics.HYD_BURST_A] > 0.0), bool(row[dynamics.HYD_BURST_B] > 0.0)

    def valve_flow(self, joint: str) -> float:
        """Flow the pump delivers into the joint's valve section (m³/s, + extend)."""
        return float(self.aux[dynamics.AUX_FLOW0 + _INDEX[joint]])

    def spool(self, joint: str) -> float:
        """The joint's spool position (-1..1 of full stroke)."""
        return float(self.x[dynamics.SPOOL + _INDEX[joint]])

    @property
    def pump_pressure(self) -> float:
        return float(self.aux[dynamics.AUX_PUMP_PRESSURE])

    @property
    def pump_flow_delivered(self) -> float:
        """Flow the valve sections draw from the pump (m³/s); the rest goes over the bypass."""
        return float(self.aux[dynamics.AUX_PUMP_DELIVERED])

    @property
    def pump_energy_j(self) -> float:
        return float(self.x[dynamics.E_PUMP])

    @property
    def load_sensing_energy_j(self) -> float:
        """What a load-sensing variable pump would have delivered: ∫ p_pump·(flow drawn) dt (Münzer §6.4.1)."""
        return float(self.x[dynamics.E_LOAD_SENSING])

    @property
    def actuator_energy_j(self) -> float:
        return float(self.x[dynamics.E_ACTUATORS])
