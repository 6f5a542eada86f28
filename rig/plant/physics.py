"""The plant's physical parameters: the crane file's `[mechanics]`, `[hydraulics]`, `[valve_dynamics]`,
`[overcentre]`, `[supply]` and `[sensors]` tables, checked and packed into the arrays the compiled
dynamics take. Units at the edge (bar, L, ms, GPa) become SI here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.model.structure import StructureSpec
from cranehil.model.units import BAR, LPM, G
from cranehil.runtime.config import Config, ConfigError

from . import dynamics as D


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
    cfg = crane.tables
    mech, hyd_cfg, valve, oc, supply, sens = (cfg.section(k) for k in (
        "mechanics", "hydraulics", "valve_dynamics", "overcentre", "supply", "sensors"))
    structure = crane.structure
    sc = np.zeros(D.N_SCALARS)
    sc[D.L1] = crane.l1_m
    sc[D.M1] = structure.shoulder_mass_kg
    sc[D.M2] = structure.extension_mass_kg
    sc[D.M_EXT] = structure.extension_moving_mass_kg
    sc[D.C1] = structure.shoulder_com_fraction
    sc[D.C2] = structure.extension_com_fraction
    sc[D.SUPPLY_P] = crane.supply_pressure_pa
    rope_ea = mech.number("rope_axial_stiffness_n", 1.0e7, minimum=1e3)  # Ø10 mm steel wire rope ≈ 8e6 N
    set_payload(sc, structure.tool_mass_kg, 0.0, 0.0, rope_ea)
    sc[D.J_SLEW] = mech.number("slew_inertia_kg_m2", minimum=1.0)
    sc[D.K_SHOULDER] = structure.shoulder_stiffness_n_m_per_rad
    sc[D.EI_EXT] = structure.extension_ei_n_m2
    sc[D.ZETA_S] = mech.number("structural_damping_ratio", minimum=0.0, maximum=1.0)
    sc[D.K_STOP] = mech.number("endstop_stiffness_n_m_per_rad", minimum=1.0)
    sc[D.BULK] = structure.bulk_modulus_pa
    sc[D.VISC] = structure.viscous_n_per_m_s
    sc[D.CUSHION_L] = hyd_cfg.number("cushion_length_m", 0.0, minimum=0.0)
    sc[D.CUSHION_MIN] = hyd_cfg.number("cushion_residual_opening", 0.1, minimum=0.01, maximum=1.0)
    sc[D.Q_PUMP] = 0.0 if crane.supply_pressure_pa > 0 else crane.pump_flow_m3s
    sc[D.RELIEF] = crane.relief_pa
    sc[D.MARGIN] = supply.number("ls_margin_bar", minimum=0.0) * BAR
    sc[D.P_TANK] = supply.number("tank_bar", minimum=0.0) * BAR
    sc[D.DP_COMP] = valve.number("compensator_dp_bar", minimum=0.1) * BAR
    dynamics = crane.valve_dynamics
    sc[D.DP_MO] = dynamics.meter_out_dp_pa
    sc[D.WN] = dynamics.natural_frequency_rad_s
    sc[D.ZETA_V] = dynamics.damping_ratio
    sc[D.RATE] = valve.number("rate_limit_per_s", minimum=0.1)
    oc_joints = set(oc.get("joints", list))
    if not oc_joints <= set(JOINTS):
        raise ConfigError(f"{cfg.source}: [overcentre] joints must be among {', '.join(JOINTS)}")
    if oc_joints:  # a crane without holding valves needs no valve data
        sc[D.OC_PILOT] = oc.number("pilot_ratio", minimum=0.0)
        sc[D.OC_CRACK] = oc.number("crack_bar", minimum=0.0) * BAR
        sc[D.OC_SPAN] = oc.number("span_bar", minimum=0.1) * BAR
        sc[D.OC_DP] = oc.number("open_dp_bar", minimum=0.1) * BAR
    sc[D.GRAV] = G
    coulomb = _list(hyd_cfg, "coulomb_n", 4)
    dead = structure.dead_volume_m3
    geo = np.zeros((4, D.N_GEO))
    hyd = np.zeros((4, D.N_HYD))
    flow = np.zeros((4, D.N_FLOW))
    lim = np.zeros((4, 2))
    kinds = {"pivot": D.KIND_PIVOT, "rotary": D.KIND_ROTARY, "linear": D.KIND_LINEAR,
             "quadrangle": D.KIND_QUADRANGLE}
    for j, name in enumerate(JOINTS):
        spec = crane.joint(name)
        if spec.locked and name in ("shoulder", "elbow"):
            raise ConfigError(f"{cfg.source}: [joints.{name}] only the slew and the extension can be locked")
        if spec.orifice_gain > 0 and spec.areas.regenerative:
            raise ConfigError(f"{cfg.source}: [joints.{name}] a regenerative circuit needs a pvg valve")
        g = spec.geometry
        geo[j, :6] = [kinds[g.kind], g.pivot_a_m, g.pivot_b_m, g.offset_rad, g.sign, g.gear_m_per_rad]
        geo[j, 6:6 + len(g.quadrangle)] = g.quadrangle
        ends = sorted((g.length(spec.minimum), g.length(spec.maximum)))
        hyd[j] = [spec.areas.piston_m2, spec.areas.annulus_m2, float(spec.areas.regenerative), dead, dead,
                  ends[0], ends[1], coulomb[j], float(name in oc_joints), float(spec.locked)]
        fc = spec.flow
        flow[j] = [fc.extend.deadband, fc.retract.deadband, *fc.extend.coefficients, *fc.retract.coefficients,
                   spec.rated_flow_m3s, float(spec.orifice_gain > 0), spec.orifice_gain]
        lim[j] = [spec.minimum, spec.maximum]
    offsets = _list(sens, "angle_offset_rad", 4)
    sensors = SensorSpec(
        angle_noise_rad=sens.number("angle_noise_rad", minimum=0.0),
        angle_resolution_rad=sens.number("angle_resolution_rad", minimum=0.0),
        offsets=tuple(offsets),
        length_noise_m=sens.number("length_noise_m", minimum=0.0),
        pressure_noise_pa=sens.number("pressure_noise_bar", minimum=0.0) * BAR,
        strain_noise_um_m=sens.number("strain_noise_um_m", minimum=0.0),
        wire_noise_m=sens.number("wire_noise_m", minimum=0.0),
        wire_base_m=sens.number("wire_base_m", minimum=1.0),
    )
    return PlantPhysics(sc, geo, hyd, flow, lim, dynamics.delay_s,
                        hyd_cfg.number("hose_resistance_bar_per_lpm", minimum=0.0) * BAR / LPM,
                        sensors, structure, rope_ea)


def set_payload(sc: np.ndarray, tool_kg: float, load_kg: float, rope_m: float, rope_ea_n: float,
                rope_damping_ratio: float = 0.05) -> None:
    """The tool and a rigid load at the tip, or the load on a rope of `rope_m` (stiffness EA/l, damped)."""
    if rope_m < 0:
        raise ValueError(f"rope length {rope_m} m must not be negative")
    hanging = rope_m > 0 and load_kg > 0
    sc[D.LOAD] = tool_kg + (0.0 if hanging else load_kg)
    sc[D.M_PAYLOAD] = load_kg if hanging else 0.0
    sc[D.ROPE_L] = rope_m
    sc[D.ROPE_K] = rope_ea_n / rope_m if hanging else 0.0
    sc[D.ROPE_C] = 2.0 * rope_damping_ratio * math.sqrt(sc[D.ROPE_K] * load_kg) if hanging else 0.0


def wire_lengths(x: float, y: float, base_m: float) -> tuple[float, float]:
    return math.hypot(x, y), math.hypot(base_m - x, y)
