"""`cranehil analyze LOG.mcap [--out DIR]`: a recording's metrics, PNG plots and one HTML report."""

from __future__ import annotations

import argparse
from pathlib import Path

from cranehil.commands import summary
from cranehil.runtime.strict_json import emit_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("analyze", help=summary("analyze"))
    p.add_argument("log", type=Path, metavar="LOG.mcap")
    p.add_argument("--out", type=Path, help="folder for the PNGs and report.html (default: LOG's name + -report)")
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from cranehil.rig.recording.log_reader import LogFrames
    from cranehil.tools.analysis import analyze
    from cranehil.tools.report import write_report
    total = LogFrames(args.log).frame_count
    with tqdm(total=total, unit="frame", unit_scale=True, leave=False, disable=args.json) as bar:
        result = analyze(args.log, bar.update)
    out = args.out or args.log.with_name(f"{args.log.stem}-report")
    files = write_report(result, out, f"{args.log.name}" + (f" ({result.scenario})" if result.scenario else ""))
    if args.json:
        emit_json({**result.metrics, "report": str(files[-1])})
        return 0
    for key, value in result.metrics.items():
        print(f"  {key:34s} {value:.6g}")
    print(f"report: {files[-1]} ({len(files) - 1} plots)")
    return 0
