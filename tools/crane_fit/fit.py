"""A crane fitted to a log: every estimate `cranehil fit` makes, from the machine bus alone, in one pass."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from distributed import Client

from cranehil.model.crane import CraneSpec
from cranehil.tools.batch import dask_client

from .bus_log import BusLog, read_bus_log
from .estimate import Estimate
from .friction import fit_friction
from .holds import holds_alone, rests
from .pump import fit_pump
from .ringing import Ringing, Springs, fit_springs, ringing
from .statics import Statics, fit_statics, poses
from .valve_flow import FlowScaleFit, fit_flow_scale, flow_points, measured_curve

DIRECTIONS = (("extend", 1.0), ("retract", -1.0))


@dataclass
class CraneFit:
    log: Path
    crane: CraneSpec                  # the data sheet the fit starts from
    duration_s: float
    valves: dict[str, dict[str, FlowScaleFit]]   # joint → direction → fit
    statics: Statics
    friction: Estimate
    pump_flow_m3s: Estimate
    springs: Springs
    releases: list[Ringing] = field(default_factory=list)
    rejected_frames: int = 0

    def estimates(self) -> dict[str, Estimate]:
        """Every estimate by a dotted name (valves.shoulder.extend.flow_scale, payload_kg, ...)."""
        out = {}
        for joint, dirs in self.valves.items():
            for direction, fit in dirs.items():
                out[f"valves.{joint}.{direction}.flow_scale"] = fit.flow_scale
                out[f"valves.{joint}.{direction}.deadband"] = fit.deadband
        s = self.statics
        out |= {"payload_kg": s.payload_kg, "mass_scale": s.mass_scale, "strain_gauge_scale": s.strain_factor,
                "friction_scale": self.friction, "pump_flow_m3s": self.pump_flow_m3s,
                "beam_stiffness_scale": self.springs.beams, "bulk_modulus_scale": self.springs.oil}
        return out


def fit_log(source: str | Path | BusLog, crane: CraneSpec, client: Client | None = None) -> CraneFit:
    """Fit `crane`'s data sheet to a log: its path (MCAP or any log python-can reads) or its machine bus read.
    The plant's impulse tests run on `client`'s Dask cluster (None: a local one for the call)."""
    log = source if isinstance(source, BusLog) else read_bus_log(source)
    if client is None:
        with dask_client() as own:
            return fit_log(log, crane, own)
    sheet_pump = fit_pump(log, crane, lambda joint, spool: crane.joint(joint).flow.flow(spool))   # a first look
    valves = {}
    for joint, spec in crane.joints.items():
        others = [o.valve_number for o in crane.joints.values() if o is not spec]
        points = flow_points(log, spec, others, sheet_pump.value if sheet_pump.identified else math.inf)
        curves = {"extend": spec.flow.extend, "retract": spec.flow.retract}
        valves[joint] = {d: fit_flow_scale(points, curves[d], spec.rated_flow_m3s, sign) for d, sign in DIRECTIONS}
    found = rests(log, [s.valve_number for s in crane.joints.values()])
    statics = fit_statics(crane, poses(log, crane, found))
    payload, mass = statics.payload_kg.value, statics.mass_scale.value
    moving = mass * crane.structure.extension_moving_mass_kg + crane.structure.tool_mass_kg + payload
    mine = crane.joint("extension").valve_number
    others = [s.valve_number for s in crane.joints.values() if s.valve_number != mine]
    friction = fit_friction(log, crane, holds_alone(log, mine, others), moving)
    pump = fit_pump(log, crane, lambda joint, spool: _fitted_flow(crane, valves, joint, spool))
    releases = [r for r in (ringing(log, rest) for rest in found) if r is not None]
    return CraneFit(log.path, crane, log.duration_s, valves, statics, friction, pump,
                    fit_springs(crane, releases, mass, payload, client), releases, log.rejected)


def _fitted_flow(crane: CraneSpec, valves: dict[str, dict[str, FlowScaleFit]], joint: str, spool: float) -> float:
    """The flow (m³/s, unsigned) the fitted valve of `joint` passes at `spool`."""
    spec = crane.joint(joint)
    direction, curve = ("extend", spec.flow.extend) if spool >= 0 else ("retract", spec.flow.retract)
    return measured_curve(valves[joint][direction], curve).flow(abs(spool))
