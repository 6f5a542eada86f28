"""`cranehil sweep SCENARIO`: many runs of one scenario (grids, seeds, a random sample) on Dask, one table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from cranehil.commands import cluster_options, summary
from cranehil.config import ConfigError
from cranehil.runtime.strict_json import emit_json

if TYPE_CHECKING:
    from cranehil.tools.sweep import SweepPlan


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help=summary("sweep"),
                       description="The cartesian product of the grids, the random sample and the seeds, each run "
                                   "a Dask task; one row per run in DIR/results.csv and .parquet, a plot per swept "
                                   "key and DIR/index.html. Exit 1 if any run failed its bounds or crashed.")
    p.add_argument("scenario", metavar="SCENARIO", help="a bundled scenario name or a TOML file")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key in every run (repeatable)")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="sweep a key over these values (repeatable: the product of all grids)")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=int, metavar="N", help="run every point with seeds 1..N")
    seeds.add_argument("--seed-list", metavar="S1,S2,...", help="run every point with these seeds")
    p.add_argument("--random", action="append", default=[], metavar="KEY=LOW:HIGH",
                   help="draw the key uniformly in [LOW, HIGH] (repeatable; with --samples)")
    p.add_argument("--samples", type=int, default=0, metavar="N", help="random draws (with --random)")
    p.add_argument("--sample-seed", type=int, default=0, metavar="S", help="seed of the random sample (default 0)")
    cluster_options(p)
    p.add_argument("--out", type=Path, metavar="DIR", help="results folder (default out/sweep-<scenario>)")
    p.add_argument("--keep-mcap", action="store_true", help="record every run into DIR/runs/")
    p.add_argument("--json", action="store_true", help='print {"runs": [...], "summary": {...}}')
    p.set_defaults(func=main)


def _plan(args: argparse.Namespace) -> tuple[SweepPlan, list[str]]:
    from cranehil.tools.sweep import SEED_MAX, SweepPlan, parse_grid, parse_range, parse_seeds
    if args.seeds is not None and not 1 <= args.seeds <= SEED_MAX:
        raise ConfigError(f"--seeds {args.seeds}: must be in 1..{SEED_MAX}")
    if args.random and args.samples < 1:
        raise ConfigError("--random needs --samples N (N >= 1)")
    if args.samples and not args.random:
        raise ConfigError("--samples needs at least one --random KEY=LOW:HIGH")
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {args.out}: exists and is not a folder")
    grid = [parse_grid(g) for g in args.grid]
    random = [parse_range(r) for r in args.random]
    keys = [k for k, _ in grid] + [k for k, _ in random]
    repeated = sorted({k for k in keys if keys.count(k) > 1} | ({"seed"} & set(keys) if args.seeds or
                                                                 args.seed_list else set()))
    if repeated:
        raise ConfigError(f"swept more than once: {', '.join(repeated)}")
    seeds = list(range(1, args.seeds + 1)) if args.seeds else parse_seeds(args.seed_list) if args.seed_list else None
    return SweepPlan(args.scenario, list(args.sets), dict(grid), seeds, dict(random), args.samples,
                     args.sample_seed), keys


def main(args: argparse.Namespace) -> int:
    from cranehil.progress import progress as progress_bar
    from cranehil.tools.batch import BatchInterrupted, batch
    from cranehil.tools.sweep import plan_runs, row, run_point
    plan, keys = _plan(args)
    out = args.out or Path("out") / f"sweep-{Path(args.scenario).stem}"
    runs = plan_runs(plan, out / "runs" if args.keep_mcap else None)   # every run checked before any starts
    failed = 0
    with progress_bar(len(runs), "run", "sweep", disable=args.json) as bar:
        def progress(outcome) -> None:
            nonlocal failed
            failed += outcome.error is not None or not outcome.value["ok"]
            bar.set_postfix(failed=failed)
            bar.update()
        try:
            outcomes = batch(run_point, runs, workers=args.workers, scheduler=args.scheduler, progress=progress)
            interrupted = False
        except BatchInterrupted as stop:
            outcomes, interrupted = stop.outcomes, True
    rows = [o.value if o.error is None else row(runs[o.index], {}, {}, error=o.error) for o in outcomes]
    totals = _report(rows, keys, out, args)
    if interrupted:
        print(f"cranehil sweep: interrupted; the {len(rows)} runs finished are in {out}", file=sys.stderr)
        return 130
    return 0 if totals["passed"] == len(runs) else 1


def _report(rows: list[dict], keys: list[str], out: Path, args: argparse.Namespace) -> dict:
    from cranehil.rig.scenario import load_scenario
    from cranehil.tools.sweep_report import plot_key, plot_seeds, write_page, write_tables
    from cranehil.tools.sweep_report import summary as totals_of  # not the command's help summary
    totals = totals_of(rows)
    out.mkdir(parents=True, exist_ok=True)
    tables = write_tables(rows, out)
    bounds = load_scenario(args.scenario, list(args.sets)).bounds
    images = []
    for key in keys:
        images.append(out / f"{key.replace('/', '_')}.png")
        plot_key(rows, key, keys, images[-1], bounds)
    if len({r["params"].get("seed") for r in rows}) > 1:   # the spread over the seeds
        images.append(out / "seeds.png")
        plot_seeds(rows, keys, bounds, images[-1])
    page = write_page(rows, totals, images, out, f"sweep of {args.scenario}")
    if args.json:
        emit_json({"runs": rows, "summary": totals})
        return totals
    print(f"{totals['runs']} runs: {totals['passed']} passed, {totals['failed_bounds']} failed their bounds, "
          f"{totals['errors']} crashed")
    for row in rows:
        if not row["ok"]:
            params = ", ".join(f"{k}={v}" for k, v in row["params"].items())
            what = row["error"] or ", ".join(k for k, ok in row["passed"].items() if not ok)
            print(f"  FAIL {params}: {what}")
    for key, value in totals["worst"].items():
        print(f"  worst {key:28s} {value:.4g}")
    print("results: " + ", ".join(str(p) for p in [*tables, page]))
    return totals
