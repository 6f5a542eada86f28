"""A crane parameter set (the nominal data sheet, a TOML under `cranes/` or any file) as typed, validated values
in SI units, loaded once: from a path or a bundled name (`load_crane`) or from text (`crane_from_text`, a
recording's attachment). The spec carries the structure and the valve dynamics it implies and the file's
tables (for the plant's own), so no reader goes back to the file.

Angles are given in degrees and flows in L/min in the file (the edge) and held
in radians and m³/s here. A missing or malformed key fails with the file and the
key named. Two valve kinds: `pvg` (pressure-compensated flow control through the
ten-constant characteristic, the default) and `orifice` (an uncompensated
4/3 spool valve, Q = C_d·w·x_v·√(2Δp/ρ), Villa Escusol eq. 3.51-3.56, whose
rated flow is taken at full stroke with half the supply pressure across each
land). Two supplies: a fixed `pump` with load sensing (the default) and a
`constant_pressure` source. A joint marked `locked` is held by the plant where
it starts (the Usewood set has no slew and no telescope).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from cranehil.config import Config, ConfigError, resolve_named

from .cylinder import CylinderAreas, CylinderGeometry
from .flow_characteristic import DirectionCurve, FlowCharacteristic
from .structure import StructureSpec, structure_from
from .units import BAR, LPM
from .valve_dynamics import ValveDynamics, valve_dynamics_from

JOINTS = ("slew", "shoulder", "elbow", "extension")
CRANE_DIR = Path(__file__).resolve().parent / "cranes"   # the bundled nominal data sheets


@dataclass(frozen=True)
class JointSpec:
    name: str
    minimum: float  # rad, or m for the extension
    maximum: float
    geometry: CylinderGeometry
    areas: CylinderAreas
    valve_number: int
    rated_flow_m3s: float
    flow: FlowCharacteristic
    orifice_gain: float = 0.0  # orifice valves: m³/s per √Pa at full stroke; 0 for PVG sections
    locked: bool = False


@dataclass(frozen=True)
class CraneSpec:
    name: str
    source: str                   # where it was read from, for messages
    file_name: str                # the file's own name (`hmf680.toml`), as a recording attaches it
    text: str                     # the file as read, for the recording
    l1_m: float
    rated_load_kg: float          # the payload the crane is rated for at its reach (kg; inf: no rating given)
    joints: dict[str, JointSpec]
    pump_flow_m3s: float          # inf for a constant-pressure source
    relief_pa: float
    supply_pressure_pa: float     # constant-pressure source; 0 for the load-sensing pump
    structure: StructureSpec
    valve_dynamics: ValveDynamics
    tables: Config                # the whole file, for the plant's own tables
    # what the crane's controller is equipped with ([controller]), on by default in a scenario on this crane
    damping_schedule: bool = False          # the damping gains tuned over the natural frequency for this crane
    deflection_compensation: bool = False   # its strain gauge fitted and calibrated for the compensation

    def joint(self, name: str) -> JointSpec:
        return self.joints[name]


def _curve(c: Config, direction: str, rated: float) -> DirectionCurve:
    coeffs = c.get(f"flow_{direction}", list)
    if len(coeffs) != 4 or not all(isinstance(v, int | float) for v in coeffs):
        raise ConfigError(f"{c.source}: [{c.path}] key 'flow_{direction}' must be 4 numbers (fractions of rated flow)")
    try:
        return DirectionCurve(c.number(f"deadband_{direction}", minimum=0.0, maximum=0.9),
                              tuple(rated * float(v) for v in coeffs))
    except ValueError as exc:
        raise ConfigError(f"{c.source}: [{c.path}] {exc}") from None


def _orifice_gain(valve: Config, fluid_density_kg_m3: float) -> float:
    """C_d·w·x_v,max·√(2/ρ) with the area gradient w = π·d_spool (Villa Escusol eq. 3.49-3.51)."""
    w = math.pi * valve.number("spool_diameter_m", minimum=1e-4)
    return (valve.number("discharge_coefficient", minimum=0.01, maximum=1.0) * w
            * valve.number("stroke_m", minimum=1e-6) * math.sqrt(2.0 / fluid_density_kg_m3))


def _joint(name: str, c: Config, supply_pa: float, fluid_density_kg_m3: float) -> JointSpec:
    unit = c.get("unit", str, "deg")
    scale = math.radians(1.0) if unit == "deg" else 1.0
    cyl = c.section("cylinder")
    kind = cyl.get("kind", str)
    if kind == "pivot":
        geometry = CylinderGeometry("pivot", cyl.number("pivot_a_m", minimum=0.01),
                                    cyl.number("pivot_b_m", minimum=0.01),
                                    math.radians(cyl.number("offset_deg")), cyl.number("sign", 1.0))
    elif kind == "quadrangle":
        angles = [math.radians(cyl.number(f"beta{i}_deg")) for i in range(3, 8)]
        links = [cyl.number(f"l{i}_m", minimum=0.01) for i in range(3, 8)]
        geometry = CylinderGeometry("quadrangle", quadrangle=(*angles, *links))
    elif kind == "rotary":
        geometry = CylinderGeometry("rotary", gear_m_per_rad=cyl.number("gear_m_per_rad", minimum=1e-6))
    elif kind == "linear":
        geometry = CylinderGeometry("linear")
    else:
        raise ConfigError(f"{c.source}: [{cyl.path}] key 'kind' must be pivot, quadrangle, rotary or linear, "
                          f"got {kind!r}")
    areas = CylinderAreas.from_bore(cyl.number("bore_m", minimum=0.001), cyl.number("rod_m", minimum=0.0),
                                    cyl.get("regenerative", bool, False))
    valve = c.section("valve")
    valve_kind = valve.get("kind", str, "pvg")
    gain = 0.0
    if valve_kind == "pvg":
        rated = valve.number("rated_flow_lpm", minimum=0.1) * LPM
        flow = FlowCharacteristic(_curve(valve, "extend", rated), _curve(valve, "retract", rated))
    elif valve_kind == "orifice":
        if supply_pa <= 0.0:
            raise ConfigError(f"{c.source}: [{valve.path}] orifice valves need a constant-pressure [pump]")
        gain = _orifice_gain(valve, fluid_density_kg_m3)
        rated = gain * math.sqrt(supply_pa / 2.0)
        linear = DirectionCurve(valve.number("deadband", 0.0, minimum=0.0, maximum=0.9), (0.0, rated, 0.0, 0.0))
        flow = FlowCharacteristic(linear, linear)
    else:
        raise ConfigError(f"{c.source}: [{valve.path}] key 'kind' must be pvg or orifice, got {valve_kind!r}")
    locked = c.get("locked", bool, False)
    lo, hi = c.number("min") * scale, c.number("max") * scale
    if lo > hi or (lo == hi and not locked):
        raise ConfigError(f"{c.source}: [{c.path}] min must be below max")
    return JointSpec(name, lo, hi, geometry, areas, int(valve.number("number", minimum=0, maximum=15)), rated, flow,
                     gain, locked)


def load_crane(name_or_path: str | Path) -> CraneSpec:
    """A bundled crane set by name (`hmf680`) or a crane file by path."""
    path = crane_file(str(name_or_path))
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    return crane_from_text(text, str(path), path.name)


def _equipped(cfg: Config) -> dict[str, bool]:
    """The crane file's [controller] table: the features the controller has what it needs for on this crane (a
    file without one, as recordings from before it carry: none)."""
    if "controller" not in cfg:
        return {}
    table = cfg.section("controller")
    table.check_known({"damping_schedule", "deflection_compensation"})
    return {key: table.get(key, bool, False) for key in ("damping_schedule", "deflection_compensation")}


def crane_from_text(text: str, source: str, file_name: str) -> CraneSpec:
    """A crane from its TOML text; `source` names it in errors, `file_name` is the file's own name."""
    cfg = Config.parse(text, source)
    pump = cfg.section("pump")
    pump_kind = pump.get("kind", str, "pump")
    if pump_kind == "pump":
        flow_m3s, supply_pa = pump.number("flow_lpm", minimum=0.1) * LPM, 0.0
    elif pump_kind == "constant_pressure":
        flow_m3s, supply_pa = math.inf, pump.number("pressure_bar", minimum=1.0) * BAR
    else:
        raise ConfigError(f"{cfg.source}: [pump] key 'kind' must be pump or constant_pressure, got {pump_kind!r}")
    density = cfg.section("hydraulics").number("density_kg_m3", 850.0, minimum=100.0)
    joints_cfg = cfg.section("joints")
    joints = {name: _joint(name, joints_cfg.section(name), supply_pa, density) for name in JOINTS}
    numbers = [j.valve_number for j in joints.values()]
    if len(set(numbers)) != len(numbers):
        raise ConfigError(f"{cfg.source}: [joints] valve numbers must be unique, got {numbers}")
    l1_m = cfg.section("geometry").number("l1_m", minimum=0.1)
    # a crane file without [rating] (as recordings from before it carry) sets no limit on the load
    rated_load_kg = cfg.section("rating").number("load_kg", minimum=0.0) if "rating" in cfg else math.inf
    return CraneSpec(
        name=cfg.get("name", str),
        source=source,
        file_name=file_name,
        text=text,
        l1_m=l1_m,
        rated_load_kg=rated_load_kg,
        joints=joints,
        pump_flow_m3s=flow_m3s,
        relief_pa=pump.number("relief_bar", minimum=1.0) * BAR,
        supply_pressure_pa=supply_pa,
        structure=structure_from(cfg, l1_m),
        valve_dynamics=valve_dynamics_from(cfg.section("valve_dynamics")),
        tables=cfg,
        **_equipped(cfg),
    )


def crane_file(name_or_path: str) -> Path:
    """A bundled crane set by name (`hmf680`) or a crane file by path."""
    return resolve_named(name_or_path, CRANE_DIR, "crane")
