"""`cranehil fit LOG --out my-crane.toml`: a crane file fitted to a crane's own log (its machine bus only);
`cranehil fit --plan --out plan.toml`: the experiment to record for it.

Prints every estimate with its standard deviation, or as not identified (the data sheet's value kept), and
each release's natural frequency and damping; `--json` the same as one line. The rig's plant, kicked at each
release's pose for the stiffness fit, runs on a Dask cluster (`--workers N`, `--scheduler ADDRESS`). The
crane file it writes is a crane file like the bundled ones: `run`, `sweep` and `test` take it
(`--set crane="'my-crane.toml'"`), and `resim --plant my-crane.toml` re-runs a recording on it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from cranehil.commands import check_output, cluster_options, summary
from cranehil.config import ConfigError
from cranehil.runtime.strict_json import emit_json

SI_TO_SHOWN = {"m3/s": (6e4, "L/min")}   # what the table prints a unit as
MAX_LOAD_KG = 1e5


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit", help=summary("fit"))
    p.add_argument("log", type=Path, nargs="?", metavar="LOG",
                   help="an MCAP recording or any CAN log python-can reads (candump .log, .blf, .asc)")
    p.add_argument("--crane", help="the data sheet to start from (bundled name or TOML path; default: the one a "
                                   "cranehil recording attached, else hmf680)")
    p.add_argument("--out", type=Path, required=True, metavar="TOML", help="the crane file (or with --plan the "
                                                                            "scenario) to write")
    p.add_argument("--plan", action="store_true", help="write the experiment scenario to record instead")
    p.add_argument("--load-kg", type=float, default=0.0, help="with --plan: the payload at the tool (kg)")
    p.add_argument("--json", action="store_true", help="print the estimates as JSON")
    cluster_options(p)   # where the plant's impulse tests run
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    _check_options(args)
    crane = _crane(args.crane) if args.crane or args.plan else None
    if args.plan:
        from cranehil.tools.crane_fit.plan import plan_text
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(plan_text(crane, args.crane or "hmf680", args.load_kg))
        print(f"plan: {args.out} (cranehil run {args.out} --out fit.mcap, then cranehil fit fit.mcap)")
        return 0
    from cranehil.tools.batch import dask_client
    from cranehil.tools.crane_fit.bus_log import read_bus_log
    from cranehil.tools.crane_fit.crane_file import fitted_crane_text
    from cranehil.tools.crane_fit.fit import fit_log
    log = read_bus_log(args.log)   # the file checked (exit 2 naming it) before its attached crane is read
    crane = crane or _recorded_crane(args.log)
    with dask_client(args.workers, args.scheduler) as client:
        fit = fit_log(log, crane, client)
    text = fitted_crane_text(fit)
    from cranehil.model.crane import crane_from_text
    crane_from_text(text, f"the fitted crane for {args.out}", args.out.name)   # it loads, or nothing is written
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    table = {name: e.as_dict() for name, e in fit.estimates().items()}
    releases = [vars(r) for r in fit.releases]
    if args.json:
        emit_json({"crane": str(args.out), "log": str(args.log), "estimates": table, "releases": releases})
    else:
        _print(fit, args.out)
    return 0


def _check_options(args: argparse.Namespace) -> None:
    """Refuse a contradictory or bad command line before anything is read or written."""
    if args.plan == (args.log is not None):
        raise ConfigError("give a LOG to fit, or --plan for the experiment (not both)")
    if not args.plan and args.load_kg:
        raise ConfigError("--load-kg: only with --plan (a log's payload is fitted)")
    for flag, given in (("--json", args.json), ("--workers", args.workers is not None),
                        ("--scheduler", args.scheduler is not None)):
        if args.plan and given:
            raise ConfigError(f"{flag}: only when fitting a LOG")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: must be at least 1")
    if not 0.0 <= args.load_kg <= MAX_LOAD_KG:
        raise ConfigError(f"--load-kg {args.load_kg:g}: must be 0 to {MAX_LOAD_KG:g} kg")
    if args.out.suffix != ".toml":
        raise ConfigError(f"--out {args.out}: a crane file or scenario is a .toml file")
    check_output("--out", args.out)
    if args.log is not None and not args.log.is_file():
        raise ConfigError(f"{args.log}: no such file")


def _crane(name: str | None):
    """The data sheet `--crane` names (default hmf680), refused naming the option if it does not load."""
    from cranehil.model.crane import load_crane
    name = name or "hmf680"
    try:
        crane = load_crane(name)
    except ConfigError as exc:
        raise ConfigError(f"--crane {name}: {exc}") from None
    return _fittable(crane, f"--crane {name}")


def _fittable(crane, where: str):
    """`crane`, refused (naming `where`) if its valves are not the flow-characteristic sections the fit models."""
    odd = [j for j, spec in crane.joints.items() if spec.orifice_gain > 0]
    if odd:
        raise ConfigError(f"{where}: the fit models PVG sections' flow characteristics; {', '.join(odd)} "
                          "are orifice valves")
    if crane.supply_pressure_pa > 0:
        raise ConfigError(f"{where}: the fit models a flow-limited pump; this crane has a constant-pressure supply")
    return crane


def _recorded_crane(log: Path):
    """The crane file a cranehil recording attached (its data sheet), else hmf680."""
    if log.suffix.lower() == ".mcap":
        from cranehil.tools.recorded_run import recorded_scenario
        scenario = recorded_scenario(log)
        if scenario is not None:
            return _fittable(scenario.crane, f"{log}: its crane {scenario.crane.name}")
    return _crane(None)


def _print(fit, out: Path) -> None:
    print(f"fit of {fit.log} ({fit.duration_s:.0f} s) to {fit.crane.file_name}: {out}")
    print(f"{'estimate':40} {'value':>12} {'sigma':>10}  unit   note")
    for name, e in fit.estimates().items():
        scale, unit = SI_TO_SHOWN.get(e.unit, (1.0, e.unit))
        sigma = f"{e.sigma * scale:10.3g}" if e.identified and math.isfinite(e.sigma) else " " * 10
        state = e.note if e.identified else f"not identified (the data sheet's): {e.note}"
        print(f"{name:40} {e.value * scale:12.5g} {sigma}  {unit:6} {state}")
    if fit.releases:
        print("releases: shoulder_deg elbow_deg extension_m  frequency_hz  damping_ratio")
        for r in fit.releases:
            print(f"          {math.degrees(r.shoulder):12.1f} {math.degrees(r.elbow):9.1f} {r.extension_m:11.2f}"
                  f"  {r.frequency_hz:12.3f}  {r.damping_ratio:13.4f}")
    if fit.rejected_frames:
        print(f"{fit.rejected_frames} frames the DBC rejected were left out")
