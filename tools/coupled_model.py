"""The linear model of the coupled shoulder and elbow loops for the stability check (Münzer ch. 4, fig. 4.1-4.2).

Per joint, in the order the signal runs: the controller's position loop on
the measured joint angle (P plus I, velocity feed-forward, gains kp 1/s and
ki 1/s²) gives a rate; the estimated geometry term and area give a flow
demand, to which the damping unit adds its spool correction −K·τs/(τs+1)·y
(y: the piston-side pressure at the shoulder, the beam strain at the elbow)
times the flow characteristic's local slope; the valve delays it (first-order
Padé of its delay) and its spool follows a 2nd-order lag; the true flow is
the demand times the flow-gain estimation error. Everything is written along
the direction of motion (raising: extending both cylinders; lowering:
retracting): the compensated flow fills the inlet chamber, the outlet chamber
empties through the spool's meter-out edge, linearised at the operating flow
(half the rated flow, its drop the meter-out Δp: ∂Q/∂p = Q/2Δp), and both
chambers are oil springs V/β. The cylinder force turns through the true
geometry term into a torque on the beam, which bends (structural spring; the
cylinder side is what the angle sensor sees) and drives the 2×2 mass matrix of
both joints, with the cylinders' viscous friction and the linearised gravity
stiffness. The joints couple through the mass matrix, as in the thesis. Not
modelled: the over-centre valves' pilot dynamics, the beams' structural
damping and Coulomb friction (all add damping or are nonlinear). Errors are
ratios true / estimated: `flow_error` (K_f/K̂_f) and `geometry_error`
(K_g/K̂_g) per joint, and `frequency_error` (f̂/f) of the natural-frequency
estimate that schedules the damping gains and the position loop's gains.
State per joint: position-error integral, Padé, spool flow and its rate
(m³/s, m³/s²), inlet and outlet pressure (Pa), damping filter; then both link
angles (rad) and rates (rad/s): 18 states. Pressure-compensated valves only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranehil.gateway.gain_schedule import DampingSchedule, pressure_loop_cap
from cranehil.gateway.joint_loop import position_gains
from cranehil.model.crane import CraneSpec
from cranehil.model.structure import StructureSpec, chamber_volumes, estimate_hz
from cranehil.model.valve_dynamics import ValveDynamics

JOINTS = ("shoulder", "elbow")
N_PER_JOINT = 7
I_INT, I_PADE, I_SPOOL, I_SPOOL_D, I_P_IN, I_P_OUT, I_FILT = range(N_PER_JOINT)
LINK, RATE = 2 * N_PER_JOINT, 2 * N_PER_JOINT + 2
N_STATES = 2 * N_PER_JOINT + 4
OPERATING_FLOW = 0.5   # of the rated flow


@dataclass(frozen=True)
class Operating:
    """The crane at one configuration and load, moving in one direction, linearised; per joint where an array."""

    direction: float                # +1 raising (extending), -1 lowering (retracting)
    inlet_m2: np.ndarray            # the area the valve feeds
    outlet_m2: np.ndarray
    piston_m2: np.ndarray
    inlet_is_piston: bool
    geometry_m_per_rad: np.ndarray  # true K_g
    inlet_compliance_m3_pa: np.ndarray   # V/β
    outlet_compliance_m3_pa: np.ndarray
    operating_flow_m3s: np.ndarray  # into the inlet chamber
    beam_stiffness_n_m_rad: np.ndarray
    flow_slope_m3s: np.ndarray      # dQ/du of the flow characteristic at the operating flow
    friction_n_m_s_rad: np.ndarray  # cylinder viscous friction on the joint, B·K_g²
    strain_per_torque: float        # µm/m per N m at the elbow's gauge
    mass_kg_m2: np.ndarray
    gravity_stiffness_n_m_rad: np.ndarray
    natural_frequency_hz: float


def operating_point(crane: CraneSpec, structure: StructureSpec, shoulder_rad: float, elbow_rad: float,
                    extension_m: float, load_kg: float, raising: bool) -> Operating:
    """Linearise the crane at a configuration; `raising` extends both cylinders, lowering retracts them."""
    for j in JOINTS:
        if crane.joint(j).orifice_gain or crane.joint(j).locked:
            raise ValueError(f"crane {crane.name!r}: the stability model needs pressure-compensated valves on "
                             f"the shoulder and elbow; joint {j!r} has an orifice valve or is locked")
    angles = (shoulder_rad, elbow_rad)
    specs = [crane.joint(j) for j in JOINTS]
    piston = np.array([s.areas.piston_m2 for s in specs])
    annulus = np.array([s.areas.annulus_m2 for s in specs])
    volumes = np.array([chamber_volumes(crane, structure, j, a) for j, a in zip(JOINTS, angles, strict=True)])
    inlet, outlet = (piston, annulus) if raising else (annulus, piston)
    v_in, v_out = (volumes[:, 0], volumes[:, 1]) if raising else (volumes[:, 1], volumes[:, 0])
    k_g = np.array([s.geometry.gain(a) for s, a in zip(specs, angles, strict=True)])
    sign = 1.0 if raising else -1.0
    flows = np.array([OPERATING_FLOW * s.rated_flow_m3s for s in specs])
    slopes = [s.flow.slope(sign * q) for s, q in zip(specs, flows, strict=True)]

    def gravity(a: float, b: float) -> np.ndarray:
        return np.array(structure.gravity_torques(crane.l1_m, extension_m, a, b, load_kg))

    h = 1e-5
    g_stiff = np.column_stack([(gravity(shoulder_rad + h, elbow_rad) - gravity(shoulder_rad - h, elbow_rad)) / (2 * h),
                               (gravity(shoulder_rad, elbow_rad + h) - gravity(shoulder_rad, elbow_rad - h)) / (2 * h)])
    return Operating(
        direction=sign, inlet_m2=inlet, outlet_m2=outlet, piston_m2=piston, inlet_is_piston=raising,
        geometry_m_per_rad=k_g, inlet_compliance_m3_pa=v_in / structure.bulk_modulus_pa,
        outlet_compliance_m3_pa=v_out / structure.bulk_modulus_pa, operating_flow_m3s=flows,
        beam_stiffness_n_m_rad=np.array([structure.shoulder_stiffness_n_m_per_rad,
                                         structure.extension_stiffness(extension_m)]),
        flow_slope_m3s=np.array(slopes), friction_n_m_s_rad=structure.viscous_n_per_m_s * k_g**2,
        strain_per_torque=structure.strain_per_torque_um_m_per_n_m,
        mass_kg_m2=structure.mass_matrix(crane.l1_m, extension_m, elbow_rad, load_kg),
        gravity_stiffness_n_m_rad=g_stiff,
        natural_frequency_hz=estimate_hz(crane, structure, shoulder_rad, elbow_rad, extension_m, load_kg)[0])


@dataclass(frozen=True)
class Gains:
    kp_per_s: float                    # the position loop's gains where the crane is stiff
    ki_per_s2: float
    schedule: DampingSchedule | None   # None: damping units off (the factory default)
    kp_per_s_per_hz: float = math.inf  # the controller's frequency rule (joint_loop.position_gains); inf: fixed

    def position(self, natural_frequency_hz: float) -> tuple[float, float]:
        return position_gains(natural_frequency_hz, self.kp_per_s, self.ki_per_s2, self.kp_per_s_per_hz)


def damping_gains(gains: Gains, op: Operating, valve: ValveDynamics, frequency_error: float,
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(K in spool fraction per unit of the signal, τ s) per joint, scheduled from the estimated frequency, the
    shoulder's capped by its pressure loop as the controller caps it."""
    if gains.schedule is None:
        return np.zeros(2), np.full(2, 0.1)
    f = op.natural_frequency_hz * frequency_error
    piston = op.inlet_compliance_m3_pa[0] if op.inlet_is_piston else op.outlet_compliance_m3_pa[0]
    cap = pressure_loop_cap(valve.natural_frequency_rad_s, op.flow_slope_m3s[0], piston)
    k_m, tau_m = gains.schedule.shoulder(f, raising=op.direction > 0, cap=cap)
    k_e, tau_e = gains.schedule.elbow_gains(f)
    return np.array([k_m, k_e]), np.array([tau_m, tau_e])


def _unit(index: int) -> np.ndarray:
    row = np.zeros(N_STATES)
    row[index] = 1.0
    return row


def system_matrix(op: Operating, valve: ValveDynamics, gains: Gains, flow_error: np.ndarray, geometry_error: np.ndarray,
                  frequency_error: float) -> np.ndarray:
    """The closed loop's state matrix (18×18) at one choice of the estimation errors.

    Built as E·ẋ = A·x: the beam's bending makes the measured angle depend on
    the cylinder force, so the chamber pressures' rates appear on both sides.
    """
    a, e = np.zeros((N_STATES, N_STATES)), np.eye(N_STATES)
    k_damp, tau = damping_gains(gains, op, valve, frequency_error)
    kp, ki = gains.position(op.natural_frequency_hz * frequency_error)
    w, z = valve.natural_frequency_rad_s, valve.damping_ratio
    torque = np.zeros((2, N_STATES))   # beam torque (N m) per joint, as a row over the states
    for i in range(2):
        o = N_PER_JOINT * i
        sign, k_g, k_s = op.direction, op.geometry_m_per_rad[i], op.beam_stiffness_n_m_rad[i]
        force = op.inlet_m2[i] * _unit(o + I_P_IN) - op.outlet_m2[i] * _unit(o + I_P_OUT)  # along the motion
        torque[i] = sign * k_g * force
        theta_c = _unit(LINK + i) + torque[i] / k_s    # what the angle sensor sees
        piston_p = _unit(o + I_P_IN) if op.inlet_is_piston else _unit(o + I_P_OUT)
        signal = piston_p if i == 0 else op.strain_per_torque * torque[i]
        # controller: rate = kp·e + ki·∫e (reference 0, e = −θ_c), flow through the estimated K_g and area
        flow_per_rate = k_g / geometry_error[i] * op.inlet_m2[i]   # through the area the flow enters by
        demand = flow_per_rate * (ki * _unit(o + I_INT) - kp * theta_c)
        demand = demand - k_damp[i] * op.flow_slope_m3s[i] * (signal - _unit(o + I_FILT))
        a[o + I_INT] = -theta_c
        a[o + I_FILT] = (signal - _unit(o + I_FILT)) / tau[i]
        if valve.delay_s > 0:   # first-order Padé: out = 2d − v, ḋ = (v − d)·2/T
            a[o + I_PADE] = (demand - _unit(o + I_PADE)) * 2.0 / valve.delay_s
            spool_in = 2.0 * _unit(o + I_PADE) - demand
        else:
            a[o + I_PADE, o + I_PADE] = -1.0
            spool_in = demand
        a[o + I_SPOOL, o + I_SPOOL_D] = 1.0
        a[o + I_SPOOL_D] = w * w * (spool_in - _unit(o + I_SPOOL)) - 2 * z * w * _unit(o + I_SPOOL_D)
        # chambers along the motion: v = sign·K_g·θ̇_c, θ̇_c = ω + (sign·K_g/k_s)·(A_in ṗ_in − A_out ṗ_out)
        flow_in = sign * flow_error[i] * _unit(o + I_SPOOL)   # the signed spool flow, along the motion
        leak = op.operating_flow_m3s[i] * op.outlet_m2[i] / op.inlet_m2[i] / (2.0 * valve.meter_out_dp_pa)
        bend = k_g * k_g / k_s
        for row, area, c, rhs in (
                (o + I_P_IN, op.inlet_m2[i], op.inlet_compliance_m3_pa[i], flow_in),
                (o + I_P_OUT, -op.outlet_m2[i], op.outlet_compliance_m3_pa[i],
                 -op.outlet_m2[i] / op.inlet_m2[i] * flow_in - leak * _unit(o + I_P_OUT))):
            # c·ṗ + area·bend·(A_in ṗ_in − A_out ṗ_out) = rhs − area·sign·K_g·ω
            e[row] = c * _unit(row) + area * bend * force
            a[row] = rhs - area * sign * k_g * _unit(RATE + i)
    # links: M·θ̈ = torque − friction·θ̇ − gravity stiffness·θ
    for i in range(2):
        a[LINK + i, RATE + i] = 1.0
    drive = torque.copy()
    drive[:, RATE:RATE + 2] -= np.diag(op.friction_n_m_s_rad)
    drive[:, LINK:LINK + 2] -= op.gravity_stiffness_n_m_rad
    a[RATE:RATE + 2] = np.linalg.solve(op.mass_kg_m2, drive)
    return np.linalg.solve(e, a)
