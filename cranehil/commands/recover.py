"""`cranehil recover IN.mcap [OUT.mcap]`: make a cut-short recording whole again."""

from __future__ import annotations

import argparse
from pathlib import Path

from cranehil.commands import check_output, summary
from cranehil.config import ConfigError
from cranehil.tools.recover import recover


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("recover", help=summary("recover"))
    p.add_argument("source", type=Path, metavar="IN.mcap")
    p.add_argument("target", type=Path, nargs="?", metavar="OUT.mcap", help="default: IN-recovered.mcap")
    p.add_argument("--force", action="store_true", help="replace OUT.mcap if it exists (without it an existing "
                                                        "OUT.mcap is refused and left as it is)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if not args.source.exists():
        raise ValueError(f"{args.source}: no such file")
    target = args.target or args.source.with_name(f"{args.source.stem}-recovered.mcap")
    check_output("OUT.mcap", target)
    if target.exists() and not args.force:
        raise ConfigError(f"{target}: exists; recover into a new file, or add --force to replace it")
    report = recover(args.source, target)
    print(f"{target}: {report.messages} messages on {report.channels} channels, {report.attachments} attachments "
          f"recovered (stopped by {report.stopped_by})")
    return 0
