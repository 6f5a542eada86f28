"""The plant's physical parameters: the crane file's `[mechanics]`, `[hydraulics]`, `[valve_dynamics]`,
`[overcentre]`, `[supply]` and `[sensors]` tables, checked and packed into the arrays the compiled
dynamics take. Units at the edge (bar, L, ms, GPa) become SI here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranehil.config import Config, ConfigError
from cranehil.model.crane import JOINTS, CraneSpec, JointSpec
from cranehil.model.cylinder import CylinderGeometry
from cranehil.model.structure import StructureSpec
from cranehil.model.units import BAR, LPM, G

from . import dynamics

_KINDS = {"pivot": dynamics.KIND_PIVOT, "rotary": dynamics.KIND_ROTARY, "linear": dynamics.KIND_LINEAR,
          "quadrangle": dynamics.KIND_QUADRANGLE}


@dataclass(frozen=True)
class SensorSpec:
    angle_noise_rad: float
    angle_resolution_rad: float
    offsets: tuple[float, float, float, float]
    length_noise_m: float
    pressure_noise_pa: float
    strain_noise_um_m: float
    wire_noise_m: float
    wire_base_m: float


@dataclass(frozen=True)
class PlantPhysics:
    scalars: np.ndarray
    geo: np.ndarray
    hyd: np.ndarray
    flow: np.ndarray
    lim: np.ndarray
    delay_s: float
    hose_pa_per_m3s: float
    sensors: SensorSpec
    structure: StructureSpec   # masses, stiffnesses and the strain gauge, as the estimate also uses them
    rope_ea_n: float           # axial stiffness EA of the rope a hanging payload is on


def _list(c: Config, key: str, n: int) -> list[float]:
    value = c.get(key, list)
    if len(value) != n or not all(isinstance(v, int | float) for v in value):
        raise ConfigError(f"{c.source}: [{c.path}] key '{key}' must be {n} numbers")
    return [float(v) for v in value]


def load_physics(crane: CraneSpec) -> PlantPhysics:
    """The packed parameters, with the tool and no payload (`set_payload` adds one)."""
    mech, hyd_cfg, valve, oc, supply, sens = (crane.tables.section(k) for k in (
        "mechanics", "hydraulics", "valve_dynamics", "overcentre", "supply", "sensors"))
    sc = np.zeros(dynamics.N_SCALARS)
    rope_ea = _mechanical_scalars(crane, mech, sc)
    _hydraulic_scalars(crane, hyd_cfg, valve, supply, sc)
    oc_joints = _overcentre_scalars(crane, oc, sc)
    geo, hyd, flow, lim = _joint_tables(crane, hyd_cfg, oc_joints, sc)
    sensors = _sensors(sens)
    return PlantPhysics(sc, geo, hyd, flow, lim, crane.valve_dynamics.delay_s,
                        hyd_cfg.number("hose_resistance_bar_per_lpm", minimum=0.0) * BAR / LPM,
                        sensors, crane.structure, rope_ea)


def _mechanical_scalars(crane: CraneSpec, mech: Config, sc: np.ndarray) -> float:
    """The beams, the slew, the end stops and the tool into `sc`; returns the rope's axial stiffness EA (N)."""
    structure = crane.structure
    sc[dynamics.L1] = crane.l1_m
    sc[dynamics.M1] = structure.shoulder_mass_kg
    sc[dynamics.M2] = structure.extension_mass_kg
    sc[dynamics.M_EXT] = structure.extension_moving_mass_kg
    sc[dynamics.C1] = structure.shoulder_com_fraction
    sc[dynamics.C2] = structure.extension_com_fraction
    rope_ea = mech.number("rope_axial_stiffness_n", 1.0e7, minimum=1e3)  # Ø10 mm steel wire rope ≈ 8e6 N
    set_payload(sc, structure.tool_mass_kg, 0.0, 0.0, rope_ea)
    sc[dynamics.J_SLEW] = mech.number("slew_inertia_kg_m2", minimum=1.0)
    sc[dynamics.K_SHOULDER] = structure.shoulder_stiffness_n_m_per_rad
    sc[dynamics.EI_EXT] = structure.extension_ei_n_m2
    sc[dynamics.ZETA_S] = mech.number("structural_damping_ratio", minimum=0.0, maximum=1.0)
    sc[dynamics.K_STOP] = mech.number("endstop_stiffness_n_m_per_rad", minimum=1.0)
    sc[dynamics.GRAV] = G
    return rope_ea


def _hydraulic_scalars(crane: CraneSpec, hyd_cfg: Config, valve: Config, supply: Config, sc: np.ndarray) -> None:
    """The oil, the end cushions, the supply and the valve sections' dynamics into `sc`."""
    sc[dynamics.SUPPLY_P] = crane.supply_pressure_pa
    sc[dynamics.BULK] = crane.structure.bulk_modulus_pa
    sc[dynamics.VISC] = crane.structure.viscous_n_per_m_s
    sc[dynamics.CUSHION_L] = hyd_cfg.number("cushion_length_m", 0.0, minimum=0.0)
    sc[dynamics.CUSHION_MIN] = hyd_cfg.number("cushion_residual_opening", 0.1, minimum=0.01, maximum=1.0)
    sc[dynamics.Q_PUMP] = 0.0 if crane.supply_pressure_pa > 0 else crane.pump_flow_m3s
    sc[dynamics.RELIEF] = crane.relief_pa
    sc[dynamics.MARGIN] = supply.number("ls_margin_bar", minimum=0.0) * BAR
    sc[dynamics.P_TANK] = supply.number("tank_bar", minimum=0.0) * BAR
    sc[dynamics.DP_COMP] = valve.number("compensator_dp_bar", minimum=0.1) * BAR
    sc[dynamics.DP_MO] = crane.valve_dynamics.meter_out_dp_pa
    sc[dynamics.WN] = crane.valve_dynamics.natural_frequency_rad_s
    sc[dynamics.ZETA_V] = crane.valve_dynamics.damping_ratio
    sc[dynamics.RATE] = valve.number("rate_limit_per_s", minimum=0.1)


def _overcentre_scalars(crane: CraneSpec, oc: Config, sc: np.ndarray) -> set[str]:
    """The joints with over-centre valves, and the valves' data into `sc` where there are any."""
    oc_joints = set(oc.get("joints", list))
    if not oc_joints <= set(JOINTS):
        raise ConfigError(f"{crane.tables.source}: [overcentre] joints must be among {', '.join(JOINTS)}")
    if oc_joints:  # a crane without holding valves needs no valve data
        sc[dynamics.OC_PILOT] = oc.number("pilot_ratio", minimum=0.0)
        sc[dynamics.OC_CRACK] = oc.number("crack_bar", minimum=0.0) * BAR
        sc[dynamics.OC_SPAN] = oc.number("span_bar", minimum=0.1) * BAR
        sc[dynamics.OC_DP] = oc.number("open_dp_bar", minimum=0.1) * BAR
    return oc_joints


def _joint_tables(crane: CraneSpec, hyd_cfg: Config, oc_joints: set[str],
                  sc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The per-joint tables geo, hyd, flow and lim, a row per joint in JOINTS order."""
    coulomb = _list(hyd_cfg, "coulomb_n", 4)
    geo, hyd = np.zeros((4, dynamics.N_GEO)), np.zeros((4, dynamics.N_HYD))
    flow, lim = np.zeros((4, dynamics.N_FLOW)), np.zeros((4, dynamics.N_LIM))
    for j, name in enumerate(JOINTS):
        spec = crane.joint(name)
        if spec.locked and name in ("shoulder", "elbow"):
            raise ConfigError(f"{crane.tables.source}: [joints.{name}] only the slew and the extension can be locked")
        if spec.orifice_gain > 0 and spec.areas.regenerative:
            raise ConfigError(f"{crane.tables.source}: [joints.{name}] a regenerative circuit needs a pvg valve")
        _geometry_row(geo[j], spec.geometry)
        _hydraulics_row(hyd[j], spec, crane.structure.dead_volume_m3, coulomb[j], name in oc_joints)
        _flow_row(flow[j], spec)
        if name in oc_joints:
            hyd[j, dynamics.HYD_OC_GAIN] = flow[j, dynamics.FLOW_RATED] / math.sqrt(sc[dynamics.OC_DP])
        lim[j, dynamics.LIM_MIN], lim[j, dynamics.LIM_MAX] = spec.minimum, spec.maximum
    return geo, hyd, flow, lim


def _geometry_row(row: np.ndarray, g: CylinderGeometry) -> None:
    """How the cylinder's length follows the joint angle: the GEO_* columns."""
    row[dynamics.GEO_KIND] = _KINDS[g.kind]
    row[dynamics.GEO_PIVOT_A] = g.pivot_a_m
    row[dynamics.GEO_PIVOT_B] = g.pivot_b_m
    row[dynamics.GEO_OFFSET] = g.offset_rad
    row[dynamics.GEO_SIGN] = g.sign
    row[dynamics.GEO_GEAR] = g.gear_m_per_rad
    row[dynamics.GEO_QUADRANGLE:dynamics.GEO_QUADRANGLE + len(g.quadrangle)] = g.quadrangle


def _hydraulics_row(row: np.ndarray, spec: JointSpec, dead_m3: float, coulomb_n: float, overcentre: bool) -> None:
    """The cylinder, its friction and its holding valve: the HYD_* columns."""
    row[dynamics.HYD_PISTON_AREA] = spec.areas.piston_m2
    row[dynamics.HYD_ANNULUS_AREA] = spec.areas.annulus_m2
    row[dynamics.HYD_REGENERATIVE] = float(spec.areas.regenerative)
    row[dynamics.HYD_DEAD_VOLUME_A] = row[dynamics.HYD_DEAD_VOLUME_B] = dead_m3
    ends = sorted((spec.geometry.length(spec.minimum), spec.geometry.length(spec.maximum)))
    row[dynamics.HYD_LENGTH_MIN], row[dynamics.HYD_LENGTH_MAX] = ends
    row[dynamics.HYD_COULOMB] = coulomb_n
    row[dynamics.HYD_OVERCENTRE] = float(overcentre)
    row[dynamics.HYD_LOCKED] = float(spec.locked)


def _flow_row(row: np.ndarray, spec: JointSpec) -> None:
    """The valve section: the FLOW_* columns."""
    curves = spec.flow
    row[dynamics.FLOW_DEADBAND_EXT] = curves.extend.deadband
    row[dynamics.FLOW_DEADBAND_RET] = curves.retract.deadband
    row[dynamics.FLOW_CURVE_EXT:dynamics.FLOW_CURVE_EXT + dynamics.N_CURVE] = curves.extend.coefficients
    row[dynamics.FLOW_CURVE_RET:dynamics.FLOW_CURVE_RET + dynamics.N_CURVE] = curves.retract.coefficients
    row[dynamics.FLOW_RATED] = spec.rated_flow_m3s
    row[dynamics.FLOW_ORIFICE_VALVE] = float(spec.orifice_gain > 0)
    row[dynamics.FLOW_ORIFICE_GAIN] = spec.orifice_gain


def _sensors(sens: Config) -> SensorSpec:
    """The `[sensors]` table: the joint sensors' noise, resolution and offsets, the pressure, strain and
    wire sensors' noise, SI."""
    offsets = _list(sens, "angle_offset_rad", 4)
    return SensorSpec(
        angle_noise_rad=sens.number("angle_noise_rad", minimum=0.0),
        angle_resolution_rad=sens.number("angle_resolution_rad", minimum=0.0),
        offsets=tuple(offsets),
        length_noise_m=sens.number("length_noise_m", minimum=0.0),
        pressure_noise_pa=sens.number("pressure_noise_bar", minimum=0.0) * BAR,
        strain_noise_um_m=sens.number("strain_noise_um_m", minimum=0.0),
        wire_noise_m=sens.number("wire_noise_m", minimum=0.0),
        wire_base_m=sens.number("wire_base_m", minimum=1.0),
    )


def set_payload(sc: np.ndarray, tool_kg: float, load_kg: float, rope_m: float, rope_ea_n: float,
                rope_damping_ratio: float = 0.05) -> None:
    """The tool and a rigid load at the tip, or the load on a rope of `rope_m` (stiffness EA/l, damped)."""
    if rope_m < 0:
        raise ValueError(f"rope length {rope_m} m must not be negative")
    hanging = rope_m > 0 and load_kg > 0
    sc[dynamics.LOAD] = tool_kg + (0.0 if hanging else load_kg)
    sc[dynamics.M_PAYLOAD] = load_kg if hanging else 0.0
    sc[dynamics.ROPE_L] = rope_m
    sc[dynamics.ROPE_K] = rope_ea_n / rope_m if hanging else 0.0
    sc[dynamics.ROPE_C] = 2.0 * rope_damping_ratio * math.sqrt(sc[dynamics.ROPE_K] * load_kg) if hanging else 0.0


def wire_lengths(x: float, y: float, base_m: float) -> tuple[float, float]:
    return math.hypot(x, y), math.hypot(base_m - x, y)
