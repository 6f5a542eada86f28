"""`cranehil calibrate flow --valve NAME`: measure a valve's flow characteristic and write it to the valve.

Without `--bus` the valve is an emulated one on an emulated crane (lockstep,
in this process): the data sheet's crane, or with `--scenario` (and `--set`)
that scenario's crane as built for its seed, the crane its runs drive; with
`--store DIR` the emulated valves keep their committed sets in DIR, where a
scenario's `valve_store = "DIR"` has its valves load them, and each set
committed gets a record beside it of the crane file, valve and crane as built
it was made on (`rig/valve_store.py`: a run on another crane is refused). With `--bus` the
tool runs on the wall clock against the valve on that bus (real or emulated
by `cranehil up`), the crane standing still otherwise and the controller in
calibration mode (it then leaves the valves alone).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from cranehil.commands import check_output, summary
from cranehil.config import ConfigError
from cranehil.model.crane import JOINTS, CraneSpec, load_crane
from cranehil.runtime.strict_json import emit_json

if TYPE_CHECKING:
    from cranehil.rig.plant.as_built import AsBuilt

EMULATED_POSE = {"slew": 0.0, "shoulder": math.radians(30.0), "elbow": math.radians(-60.0), "extension": 4.0}
LIMIT_S = 900.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help=summary("calibrate"),
                       description=__doc__.split("\n\n")[1])
    kinds = p.add_subparsers(dest="what", metavar="WHAT", required=True)
    flow = kinds.add_parser("flow", help="dead-band and cubic per direction, written to the valve")
    flow.add_argument("--valve", required=True, choices=JOINTS, help="the joint whose valve to calibrate")
    flow.add_argument("--crane", help="crane set (bundled name or TOML path; default hmf680)")
    flow.add_argument("--scenario", help="calibrate on this scenario's crane as built (bundled name or TOML path)")
    flow.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                      help="override a key of --scenario, e.g. --set plant.valves.elbow.flow_scale=1.2")
    flow.add_argument("--store", type=Path, help="folder where the emulated valves keep their committed sets "
                                                 "(default: the scenario's valve_store, if it names one)")
    flow.add_argument("--bus", help="machine bus with the valve on it; without it the valve is emulated")
    flow.add_argument("--seed", type=int, help="sensor noise seed of the emulated crane (default 1)")
    flow.add_argument("--no-write", action="store_true", help="measure and fit only; leave the valve as it was")
    flow.add_argument("--json", action="store_true", help="print the result as one JSON object")
    flow.set_defaults(func=main)


def _emulated(args: argparse.Namespace) -> tuple[CraneSpec, AsBuilt | None, int, Path | None, str | None]:
    """The crane to calibrate on (the data sheet's exactly, or a scenario's as built), the noise seed, the
    valves' store and the scenario's name."""
    if args.scenario is None:
        if args.overrides:
            raise ConfigError("--set needs --scenario: it overrides the scenario's keys")
        return load_crane(args.crane or "hmf680"), None, 1 if args.seed is None else args.seed, args.store, None
    if args.crane is not None or args.seed is not None:
        raise ConfigError("--crane and --seed come from --scenario (use --set crane=... or --set seed=...)")
    from cranehil.rig.scenario import load_scenario
    scenario = load_scenario(args.scenario, args.overrides)
    return scenario.crane, scenario.plant, scenario.seed, args.store or scenario.valve_store, scenario.name


def main(args: argparse.Namespace) -> int:
    if args.bus is not None and (args.scenario or args.store):
        raise ConfigError("--scenario and --store are for an emulated crane; with --bus the valve is the real one")
    check_output("--store", args.store, folder=True)   # the committed sets go there after the calibration
    crane, built, seed, store, scenario = _emulated(args)
    tool, nodes = _calibrated(args, crane, built, seed, store)
    rep = tool.report
    record = None
    if nodes and store is not None and rep.committed:   # an emulated valve's set: its record beside it
        from cranehil.firmware_sim.valve_node import ValveNode
        from cranehil.rig.valve_store import write_record
        valve = next(n for n in nodes if isinstance(n, ValveNode) and n.joint.name == args.valve)
        record = write_record(store, args.valve, valve.settings.number, valve.claim.name, crane, scenario, seed,
                              built.as_dict() if built is not None else None, valve.service.params.version)
    if args.json:
        emit_json(_result(args.valve, crane, rep, record))
        return 0
    _print_against_sheet(crane.joint(args.valve).flow, rep.characteristic, crane.joint(args.valve).rated_flow_m3s)
    for direction, fit in (("extend", rep.extend), ("retract", rep.retract)):
        c = fit.curve
        print(f"{direction:8s} dead-band {c.deadband:.3f}, Q = " + " + ".join(
            f"{v / crane.joint(args.valve).rated_flow_m3s:.3f}x^{i}" for i, v in enumerate(c.coefficients)) +
            f" of rated, residual {fit.residual_rms_m3s * 6e4:.3f} L/min over {fit.points} holds")
    for pct, err in rep.verify_errors:
        print(f"verify {pct:+5.0f} %: measured flow off by {100 * err:+.2f} % of rated")
    print("written and committed" if rep.committed else "not written (--no-write)")
    if record is not None:
        print(f"record of the crane it was made on: {record}")
    return 0


def _calibrated(args: argparse.Namespace, crane: CraneSpec, built: AsBuilt | None, seed: int,
                store: Path | None) -> tuple:
    """The calibration run to its end (an emulated crane in lockstep, or a real valve on the wall clock); the tool
    and the emulated nodes (none on a real bus)."""
    from cranehil.dbc.codec import bus_codecs
    from cranehil.rig.system.assembly import emulated_crane
    from cranehil.rig.system.buses import bus_ports
    from cranehil.runtime.clock import TICK_S
    from cranehil.runtime.node import Node
    from cranehil.runtime.runner import LocalRunner
    from cranehil.tools.flow_calibration import FlowCalibration
    codecs = bus_codecs()
    tool = FlowCalibration(codecs, crane.joint(args.valve), write=not args.no_write)
    emulated = args.bus is None
    nodes = emulated_crane(crane, codecs, EMULATED_POSE, seed, built=built, valve_store=store) if emulated else []
    with bus_ports(args.bus or "virtual", "virtual", "calibrate", ("machine", "rig") if emulated else ("machine",)) \
            as ports:
        if emulated:
            run = LocalRunner([*nodes, tool], ports, TICK_S, clock_node=Node("RigClock", codecs)).run_lockstep
        else:
            run = LocalRunner([tool], ports, TICK_S).run_realtime
        try:
            run(LIMIT_S, lambda: tool.done and tool.idle)
        except KeyboardInterrupt:
            tool.abort("interrupted")  # block the valve and set the original constants back before leaving
            run(2.0, lambda: tool.idle)
    if tool.error is not None:
        raise tool.error
    return tool, nodes


def _result(valve: str, crane: CraneSpec, rep, record: Path | None) -> dict:
    """The calibration as `--json` prints it: the data sheet's constants beside the measured ones."""
    from cranehil.firmware_sim.parameters import FLOW_KEYS
    return {"valve": valve, "committed": rep.committed, "record": record and str(record),
            "data_sheet": dict(zip(FLOW_KEYS, crane.joint(valve).flow.constants(), strict=True)),
            "constants": dict(zip(FLOW_KEYS, rep.characteristic.constants(), strict=True)),
            "residual_rms_m3s": {"extend": rep.extend.residual_rms_m3s, "retract": rep.retract.residual_rms_m3s},
            "hysteresis": {"extend": rep.hysteresis_extend, "retract": rep.hysteresis_retract},
            "verify_error_of_rated": {f"{pct:+.0f}%": err for pct, err in rep.verify_errors}}


def _print_against_sheet(sheet, measured, rated_m3s: float) -> None:
    """The data sheet's characteristic beside the measured one: dead-band (% of spool stroke), flow at half and
    full stroke (L/min), per direction."""
    print(f"{'':8s} {'':26s} {'data sheet':>10s} {'measured':>10s}")
    for direction in ("extend", "retract"):
        a, b = getattr(sheet, direction), getattr(measured, direction)
        rows = (("dead-band, % of stroke", 100 * a.deadband, 100 * b.deadband),
                ("flow at 50 % stroke, L/min", a.flow(0.5) * 6e4, b.flow(0.5) * 6e4),
                ("flow at full stroke, L/min", a.flow(1.0) * 6e4, b.flow(1.0) * 6e4))
        for i, (what, x, y) in enumerate(rows):
            print(f"{direction if i == 0 else '':8s} {what:26s} {x:10.2f} {y:10.2f}")
    print(f"(rated flow {rated_m3s * 6e4:.1f} L/min)")
