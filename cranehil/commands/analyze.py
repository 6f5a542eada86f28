"""`cranehil analyze LOG.mcap [--out DIR] [--compare OTHER.mcap]`: a recording's metrics and verdicts, PNG plots
and one HTML report; with `--compare`, a second run overlaid in every plot and beside it in the tables. Exit 1
when a bound or expectation of the recording's scenario failed (`--json` too), 0 when all held."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from cranehil.commands import check_output, summary
from cranehil.runtime.strict_json import emit_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("analyze", help=summary("analyze"), description="Exit 1 when the recording failed a bound or "
                       "an expectation of its scenario (--json too), 0 when all held, 2 on bad input.")
    p.add_argument("log", type=Path, metavar="LOG.mcap")
    p.add_argument("--out", type=Path, help="folder for the PNGs and report.html (default: LOG's name + -report)")
    p.add_argument("--compare", type=Path, metavar="OTHER.mcap",
                   help="another recording (e.g. a re-simulation's --out) overlaid in every plot and the tables")
    p.add_argument("--json", action="store_true", help="print the metrics (and the compared run's) as one JSON object")
    p.set_defaults(func=main)


def _analyzed(path: Path, disable: bool):
    from cranehil.progress import progress
    from cranehil.rig.recording.log_reader import LogFrames
    from cranehil.tools.analysis import analyze
    with progress(LogFrames(path).frame_count or 0, "frame", f"analyze {path.name}", disable=disable) as bar:
        return analyze(path, bar.update)


def main(args: argparse.Namespace) -> int:
    from cranehil.tools.report import write_report
    out = args.out or args.log.with_name(f"{args.log.stem}-report")
    check_output("--out", out, folder=True)
    result = _analyzed(args.log, args.json)
    other = _analyzed(args.compare, args.json) if args.compare is not None else None
    names = (args.log.name, args.compare.name if args.compare is not None else "")
    files = write_report(result, out, f"{args.log.name}" + (f" ({result.scenario})" if result.scenario else ""),
                         other, names)
    passed = result.judgement is None or not result.judgement.failed
    if args.json:
        emit_json({**result.metrics, "report": str(files[-1]),
                   "verdicts": result.judgement.as_dict()["passed"] if result.judgement else {},
                   **({"compared": other.metrics} if other is not None else {})})
        return 0 if passed else 1
    for key in dict.fromkeys([*result.metrics, *(other.metrics if other is not None else {})]):
        against = f"  {other.metrics.get(key, math.nan):12.6g}" if other is not None else ""
        print(f"  {key:34s} {result.metrics.get(key, math.nan):12.6g}{against}")
    if result.judgement is not None:
        print("  failed: " + (", ".join(result.judgement.failed) or "nothing"))
    print(f"report: {files[-1]} ({len(files) - 1} plots)")
    return 0 if passed else 1
