"""A crane parameter set (the TOML under `rig/cranes/`) as typed, validated values in SI units.

Angles are given in degrees and flows in L/min in the file (the edge) and held
in radians and m³/s here. A missing or malformed key fails with the file and the
key named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from cranehil.runtime.config import Config, ConfigError

from .cylinder import CylinderAreas, CylinderGeometry
from .flow_characteristic import DirectionCurve, FlowCharacteristic

JOINTS = ("slew", "shoulder", "elbow", "extension")
LPM = 1e-3 / 60.0  # m³/s per L/min
BAR = 1e5  # Pa per bar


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


@dataclass(frozen=True)
class CraneSpec:
    name: str
    source: str
    l1_m: float
    joints: dict[str, JointSpec]
    pump_flow_m3s: float
    relief_pa: float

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


def _joint(name: str, c: Config) -> JointSpec:
    unit = c.get("unit", str, "deg")
    scale = math.radians(1.0) if unit == "deg" else 1.0
    cyl = c.section("cylinder")
    kind = cyl.get("kind", str)
    if kind == "pivot":
        geometry = CylinderGeometry("pivot", cyl.number("pivot_a_m", minimum=0.01),
                                    cyl.number("pivot_b_m", minimum=0.01),
                                    math.radians(cyl.number("offset_deg")), cyl.number("sign", 1.0))
    elif kind == "rotary":
        geometry = CylinderGeometry("rotary", gear_m_per_rad=cyl.number("gear_m_per_rad", minimum=1e-6))
    elif kind == "linear":
        geometry = CylinderGeometry("linear")
    else:
        raise ConfigError(f"{c.source}: [{cyl.path}] key 'kind' must be pivot, rotary or linear, got {kind!r}")
    areas = CylinderAreas.from_bore(cyl.number("bore_m", minimum=0.001), cyl.number("rod_m", minimum=0.0),
                                    cyl.get("regenerative", bool, False))
    valve = c.section("valve")
    rated = valve.number("rated_flow_lpm", minimum=0.1) * LPM
    flow = FlowCharacteristic(_curve(valve, "extend", rated), _curve(valve, "retract", rated))
    lo, hi = c.number("min") * scale, c.number("max") * scale
    if lo >= hi:
        raise ConfigError(f"{c.source}: [{c.path}] min must be below max")
    return JointSpec(name, lo, hi, geometry, areas, int(valve.number("number", minimum=0, maximum=15)), rated, flow)


def load_crane(path: str | Path) -> CraneSpec:
    cfg = Config.load(path)
    joints_cfg = cfg.section("joints")
    joints = {name: _joint(name, joints_cfg.section(name)) for name in JOINTS}
    numbers = [j.valve_number for j in joints.values()]
    if len(set(numbers)) != len(numbers):
        raise ConfigError(f"{cfg.source}: [joints] valve numbers must be unique, got {numbers}")
    geometry = cfg.section("geometry")
    pump = cfg.section("pump")
    return CraneSpec(
        name=cfg.get("name", str),
        source=str(path),
        l1_m=geometry.number("l1_m", minimum=0.1),
        joints=joints,
        pump_flow_m3s=pump.number("flow_lpm", minimum=0.1) * LPM,
        relief_pa=pump.number("relief_bar", minimum=1.0) * BAR,
    )
