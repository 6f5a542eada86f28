"""The plant's physical parameters: the crane file's `[mechanics]`, `[hydraulics]`, `[valve_dynamics]`,
`[overcentre]`, `[supply]` and `[sensors]` tables, checked and packed into the arrays the compiled
dynamics take. Units at the edge (bar, L, ms, GPa) become SI here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranehil.model.crane import BAR, JOINTS, CraneSpec
from cranehil.model.structure import StructureSpec, load_structure
from cranehil.runtime.config import Config, ConfigError

from . import dynamics as D

G = 9.81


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


def _list(c: Config, key: str, n: int) -> list[float]:
    value = c.get(key, list)
    if len(value) != n or not all(isinstance(v, int | float) for v in value):
        raise ConfigError(f"{c.source}: [{c.path}] key '{key}' must be {n} numbers")
    return [float(v) for v in value]


def load_physics(crane: CraneSpec, load_kg: float = 0.0) -> PlantPhysics:
    cfg = Config.load(crane.source)
    mech, hyd_cfg, valve, oc, supply, sens = (cfg.section(k) for k in (
        "mechanics", "hydraulics", "valve_dynamics", "overcentre", "supply", "sensors"))
    structure = load_structure(crane)
    sc = np.zeros(D.N_SCALARS)
    sc[D.L1] = crane.l1_m
    sc[D.M1] = structure.shoulder_mass_kg
    sc[D.M2] = structure.extension_mass_kg
    sc[D.M_EXT] = structure.extension_moving_mass_kg
    sc[D.LOAD] = load_kg
    sc[D.J_SLEW] = mech.number("slew_inertia_kg_m2", minimum=1.0)
    sc[D.K_SHOULDER] = structure.shoulder_stiffness_n_m_per_rad
    sc[D.EI_EXT] = structure.extension_ei_n_m2
    sc[D.ZETA_S] = mech.number("structural_damping_ratio", minimum=0.0, maximum=1.0)
    sc[D.K_STOP] = mech.number("endstop_stiffness_n_m_per_rad", minimum=1.0)
    sc[D.BULK] = structure.bulk_modulus_pa
    sc[D.VISC] = hyd_cfg.number("viscous_n_per_m_s", minimum=0.0)
    sc[D.Q_PUMP] = crane.pump_flow_m3s
    sc[D.RELIEF] = crane.relief_pa
    sc[D.MARGIN] = supply.number("ls_margin_bar", minimum=0.0) * BAR
    sc[D.P_TANK] = supply.number("tank_bar", minimum=0.0) * BAR
    sc[D.DP_COMP] = valve.number("compensator_dp_bar", minimum=0.1) * BAR
    sc[D.DP_MO] = valve.number("meter_out_dp_bar", minimum=0.1) * BAR
    sc[D.WN] = valve.number("natural_frequency_rad_s", minimum=1.0)
    sc[D.ZETA_V] = valve.number("damping_ratio", minimum=0.05)
    sc[D.RATE] = valve.number("rate_limit_per_s", minimum=0.1)
    sc[D.OC_PILOT] = oc.number("pilot_ratio", minimum=0.0)
    sc[D.OC_CRACK] = oc.number("crack_bar", minimum=0.0) * BAR
    sc[D.OC_SPAN] = oc.number("span_bar", minimum=0.1) * BAR
    sc[D.OC_DP] = oc.number("open_dp_bar", minimum=0.1) * BAR
    sc[D.GRAV] = G
    oc_joints = set(oc.get("joints", list))
    if not oc_joints <= set(JOINTS):
        raise ConfigError(f"{cfg.source}: [overcentre] joints must be among {', '.join(JOINTS)}")
    coulomb = _list(hyd_cfg, "coulomb_n", 4)
    dead = structure.dead_volume_m3
    geo = np.zeros((4, 6))
    hyd = np.zeros((4, 9))
    flow = np.zeros((4, 11))
    lim = np.zeros((4, 2))
    kinds = {"pivot": D.KIND_PIVOT, "rotary": D.KIND_ROTARY, "linear": D.KIND_LINEAR}
    for j, name in enumerate(JOINTS):
        spec = crane.joint(name)
        g = spec.geometry
        geo[j] = [kinds[g.kind], g.pivot_a_m, g.pivot_b_m, g.offset_rad, g.sign, g.gear_m_per_rad]
        ends = sorted((g.length(spec.minimum), g.length(spec.maximum)))
        hyd[j] = [spec.areas.piston_m2, spec.areas.annulus_m2, float(spec.areas.regenerative), dead, dead,
                  ends[0], ends[1], coulomb[j], float(name in oc_joints)]
        fc = spec.flow
        flow[j] = [fc.extend.deadband, fc.retract.deadband, *fc.extend.coefficients, *fc.retract.coefficients,
                   spec.rated_flow_m3s]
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
    return PlantPhysics(sc, geo, hyd, flow, lim, valve.number("delay_ms", minimum=0.0) * 1e-3,
                        hyd_cfg.number("hose_resistance_bar_per_lpm", minimum=0.0) * BAR / (1e-3 / 60.0),
                        sensors, structure)


def wire_lengths(x: float, y: float, base_m: float) -> tuple[float, float]:
    return math.hypot(x, y), math.hypot(base_m - x, y)
