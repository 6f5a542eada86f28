"""`cranehil recover IN.mcap [OUT.mcap]`: make a cut-short recording whole again."""

from __future__ import annotations

import argparse
from pathlib import Path

from cranehil.commands import summary
from cranehil.tools.recover import recover


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("recover", help=summary("recover"))
    p.add_argument("source", type=Path, metavar="IN.mcap")
    p.add_argument("target", type=Path, nargs="?", metavar="OUT.mcap", help="default: IN-recovered.mcap")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if not args.source.exists():
        raise ValueError(f"{args.source}: no such file")
    target = args.target or args.source.with_name(f"{args.source.stem}-recovered.mcap")
    report = recover(args.source, target)
    print(f"{target}: {report.messages} messages on {report.channels} channels, {report.attachments} attachments "
          f"recovered (stopped by {report.stopped_by})")
    return 0
