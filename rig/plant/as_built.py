"""The crane as built: the nominal data sheet plus the deviations of one real crane, drawn from the run's seed.

A crane file is the data sheet. No crane matches it: spools are cut and
springs preloaded within tolerances, plate and welds vary, oil carries air,
seals wear, sensors are mounted and zeroed by hand. The plant of a run is
built from the nominal crane with these deviations; the valves and the
controller keep the nominal values (or what calibration and identification
wrote), so the rig can be mis-calibrated the way a real crane is.

A scenario's `[plant]` table sets `tolerance` (default 1: one standard
deviation of the spread below; 0: the nominal crane exactly) and may fix any
deviation by name, which overrides the draw:

    [plant]
    tolerance = 1.0
    pump_flow_scale = 0.9
    [plant.valves.extension]
    flow_scale = 1.25          # the physical spool's flow gain against the nominal characteristic
    deadband_scale = 1.25
    [plant.structure]
    extension_ei_scale = 0.8
    [plant.sensors.shoulder]
    offset = 0.002             # rad (m for the extension), added to the reading
    gain = 1.0

Each draw is normal with the standard deviation in `SPREAD` times the
tolerance, truncated at 2.5 sigma (a part outside that is scrapped at
inspection: it is drawn again); a factor never goes below `MIN_FACTOR`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from cranehil.config import Config
from cranehil.model.crane import JOINTS, CraneSpec, JointSpec
from cranehil.model.flow_characteristic import DirectionCurve, FlowCharacteristic

from . import dynamics
from .physics import PlantPhysics, load_physics

CUT_SIGMA = 2.5
MIN_FACTOR = 0.1   # a wide tolerance must not turn friction negative or a beam into nothing
SEED_STREAM = 0xA5B1   # the draw's own random stream, apart from the sensors' noise

# One standard deviation of each factor (1 + sigma·z) or offset, for a production loader crane of this size.
SPREAD = {
    # PVG 32 flow per spool travel: the pressure compensator's spring and the spool's metering notches vary
    # the flow gain by about ±8 % between sections of one type (two sigma).
    "flow_scale": 0.04,
    # The dead-band is the spool's overlap with the housing plus the centring spring's preload: about ±20 % of
    # its nominal width (two sigma), which is why the thesis calibrates it per valve (§3.3.1).
    "deadband_scale": 0.10,
    # A fixed pump's delivery follows the engine's speed at the working point and its volumetric efficiency
    # (0.92-0.98): about ±6 % (two sigma).
    "pump_flow_scale": 0.03,
    # Bending stiffness of the box sections: plate thickness tolerance (EN 10029 class A, ±0.4 mm on 8 mm) and
    # the welds' seams give about ±10 % (two sigma) on EI; the shoulder's stiffness likewise with its base.
    "extension_ei_scale": 0.05,
    "shoulder_stiffness_scale": 0.05,
    # Beam and jib masses: plate, paint, hoses and lubricant, about ±6 % (two sigma).
    "mass_scale": 0.03,
    # Entrained air and hose expansion change the effective bulk modulus by ±20 % (two sigma) from one crane
    # (and one warm-up) to the next.
    "bulk_modulus_scale": 0.10,
    # Seal friction (Coulomb and viscous) with temperature, wear and seal make: ±50 % (two sigma).
    "friction_scale": 0.25,
    # Strain gauge factor (±1 %), its bonding and the bridge amplifier's gain: ±4 % (two sigma).
    "strain_gauge_scale": 0.02,
    # Joint angle sensors zeroed at commissioning against a spirit level: 0.5 mrad (0.03 deg); the extension's
    # wire sensor against a tape: 1 mm. Their gains (sensor and mechanics): 0.3 %.
    "angle_offset_rad": 5e-4,
    "length_offset_m": 1e-3,
    "sensor_gain": 0.003,
}
STRUCTURE_KEYS = ("extension_ei_scale", "shoulder_stiffness_scale", "mass_scale", "bulk_modulus_scale",
                  "friction_scale", "strain_gauge_scale")


@dataclass(frozen=True)
class ValveDeviation:
    flow_scale: float = 1.0       # the physical spool's flow per travel against the nominal characteristic
    deadband_scale: float = 1.0   # its dead-band against the nominal one


@dataclass(frozen=True)
class SensorDeviation:
    offset: float = 0.0   # rad, or m for the extension: added to the reading
    gain: float = 1.0     # reading = gain · true value + offset


@dataclass(frozen=True)
class AsBuilt:
    """How one crane differs from its data sheet (all factors 1 and offsets 0: the nominal crane)."""

    tolerance: float = 0.0
    valves: dict[str, ValveDeviation] = field(default_factory=lambda: dict.fromkeys(JOINTS, ValveDeviation()))
    sensors: dict[str, SensorDeviation] = field(default_factory=lambda: dict.fromkeys(JOINTS, SensorDeviation()))
    pump_flow_scale: float = 1.0
    structure: dict[str, float] = field(default_factory=lambda: dict.fromkeys(STRUCTURE_KEYS, 1.0))

    def as_dict(self) -> dict:
        """Plain values for the recording's metadata."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> AsBuilt:
        """What `as_dict` wrote."""
        return cls(d["tolerance"], {j: ValveDeviation(**v) for j, v in d["valves"].items()},
                   {j: SensorDeviation(**v) for j, v in d["sensors"].items()}, d["pump_flow_scale"],
                   dict(d["structure"]))

    def crane(self, nominal: CraneSpec) -> CraneSpec:
        """The crane as built: valves, pump and structure deviated (friction and sensors live in the plant)."""
        s, st = nominal.structure, self.structure
        structure = dataclasses.replace(
            s, extension_ei_n_m2=s.extension_ei_n_m2 * st["extension_ei_scale"],
            shoulder_stiffness_n_m_per_rad=s.shoulder_stiffness_n_m_per_rad * st["shoulder_stiffness_scale"],
            shoulder_mass_kg=s.shoulder_mass_kg * st["mass_scale"],
            extension_mass_kg=s.extension_mass_kg * st["mass_scale"],
            extension_moving_mass_kg=s.extension_moving_mass_kg * st["mass_scale"],
            bulk_modulus_pa=s.bulk_modulus_pa * st["bulk_modulus_scale"],
            viscous_n_per_m_s=s.viscous_n_per_m_s * st["friction_scale"],
            strain_per_torque_um_m_per_n_m=s.strain_per_torque_um_m_per_n_m * st["strain_gauge_scale"])
        joints = {j: _valve(spec, self.valves[j]) for j, spec in nominal.joints.items()}
        return dataclasses.replace(nominal, joints=joints, structure=structure,
                                   pump_flow_m3s=nominal.pump_flow_m3s * self.pump_flow_scale)

    def physics(self, crane: CraneSpec) -> PlantPhysics:
        """The plant's packed parameters for `self.crane(...)`, with the cylinders' Coulomb friction as built."""
        packed = load_physics(crane)
        packed.hyd[:, dynamics.HYD_COULOMB] *= self.structure["friction_scale"]
        return packed


def _curve(c: DirectionCurve, dev: ValveDeviation) -> DirectionCurve:
    return DirectionCurve(min(c.deadband * dev.deadband_scale, 0.9),
                          tuple(k * dev.flow_scale for k in c.coefficients))


def _valve(spec: JointSpec, dev: ValveDeviation) -> JointSpec:
    flow = FlowCharacteristic(_curve(spec.flow.extend, dev), _curve(spec.flow.retract, dev))
    return dataclasses.replace(spec, flow=flow, orifice_gain=spec.orifice_gain * dev.flow_scale)


def as_built(table: Config | None, seed: int) -> AsBuilt:
    """The deviations a scenario's `[plant]` table (None: no table) gives for the run's seed."""
    table = table if table is not None else Config({}, "scenario", "plant")
    table.check_known({"tolerance", "pump_flow_scale", "valves", "structure", "sensors"})
    tolerance = table.number("tolerance", 1.0, minimum=0.0, maximum=3.0)
    rng = np.random.default_rng([seed, SEED_STREAM])

    def draw(sigma: float, centre: float) -> float:
        z = rng.standard_normal()
        while abs(z) > CUT_SIGMA:
            z = rng.standard_normal()
        value = centre + sigma * tolerance * float(z)
        return max(value, MIN_FACTOR) if centre == 1.0 else value

    valves = _valves(_sub(table, "valves"), draw)
    sensors = _sensors(_sub(table, "sensors"), draw)
    pump = draw(SPREAD["pump_flow_scale"], 1.0)
    structure_cfg = _sub(table, "structure")
    structure_cfg.check_known(set(STRUCTURE_KEYS))
    structure = {k: draw(SPREAD[k], 1.0) for k in STRUCTURE_KEYS}
    structure.update({k: structure_cfg.number(k, minimum=0.1, maximum=10.0) for k in structure_cfg.keys()})  # noqa: SIM118 - Config is not a dict
    return AsBuilt(tolerance, valves, sensors, table.number("pump_flow_scale", pump, minimum=0.05, maximum=10.0),
                   structure)


def _sub(table: Config, key: str) -> Config:
    return table.section(key) if key in table else Config({}, table.source, f"{table.path}.{key}")


def _joint_tables(table: Config) -> dict[str, Config]:
    table.check_known(set(JOINTS))
    return {j: _sub(table, j) for j in JOINTS}


def _valves(table: Config, draw) -> dict[str, ValveDeviation]:
    out = {}
    for j, cfg in _joint_tables(table).items():   # every joint draws, fixed or not: a key set leaves the rest as drawn
        cfg.check_known({"flow_scale", "deadband_scale"})
        flow, deadband = draw(SPREAD["flow_scale"], 1.0), draw(SPREAD["deadband_scale"], 1.0)
        out[j] = ValveDeviation(cfg.number("flow_scale", flow, minimum=0.01, maximum=10.0),
                                cfg.number("deadband_scale", deadband, minimum=0.0, maximum=5.0))
    return out


def _sensors(table: Config, draw) -> dict[str, SensorDeviation]:
    out = {}
    for j, cfg in _joint_tables(table).items():
        cfg.check_known({"offset", "gain"})
        sigma = SPREAD["length_offset_m"] if j == "extension" else SPREAD["angle_offset_rad"]
        offset, gain = draw(sigma, 0.0), draw(SPREAD["sensor_gain"], 1.0)
        out[j] = SensorDeviation(cfg.number("offset", offset, minimum=-0.5, maximum=0.5),
                                 cfg.number("gain", gain, minimum=0.5, maximum=2.0))
    return out
