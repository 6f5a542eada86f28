"""`cranehil energy`: the redundancy strategies' energy over the thesis's eight runs, ranked next to its figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from cranehil.commands import cluster_options, summary
from cranehil.runtime.strict_json import emit_json
from cranehil.tools.energy import PATHS, STRATEGIES, THESIS_KJ, compare, ranking, runs


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("energy", help=summary("energy"))
    p.add_argument("--strategy", action="append", choices=STRATEGIES, help="only these (repeatable)")
    p.add_argument("--path", action="append", choices=sorted(PATHS), help="only these paths (repeatable)")
    p.add_argument("--out", type=Path, help="keep the runs' MCAP files in this folder")
    cluster_options(p)
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from cranehil.progress import progress
    plan = runs(tuple(args.strategy or STRATEGIES), tuple(args.path or PATHS))
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
    with progress(len(plan), "run", "energy", disable=args.json) as bar:
        table = compare(plan, args.out, args.workers, args.scheduler, progress=lambda run: bar.update())
    ranked = ranking(table)
    if args.json:
        emit_json({"runs": {s: {r: {"energy_j": e, "path_error_rms_m": p} for r, (e, p) in rows.items()}
                            for s, rows in table.items()},
                   "ranking": [{"strategy": s, "energy_j": e, "thesis_j": THESIS_KJ[s] * 1e3}
                               for s, e in ranked]})
        return 0
    names = sorted(next(iter(table.values())))
    print(f"{'strategy':16s} " + " ".join(f"{n:>7s}" for n in names) + "   total kJ   thesis kJ  (rank)")
    thesis_rank = sorted(THESIS_KJ, key=THESIS_KJ.get)
    for rank, (strategy, total) in enumerate(ranked, 1):
        cells = " ".join(f"{table[strategy][n][0] / 1e3:7.1f}" for n in names)
        print(f"{strategy:16s} {cells}   {total / 1e3:8.1f}   {THESIS_KJ[strategy]:9.1f}  "
              f"({rank} here, {thesis_rank.index(strategy) + 1} in the thesis)")
    return 0
