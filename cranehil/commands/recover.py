"""`cranehil recover IN.mcap [OUT.mcap]`: make a cut-short recording whole again; with `--upgrade`, convert a
format-1 recording to the format cranehil reads."""

from __future__ import annotations

import argparse
from pathlib import Path

from cranehil.commands import check_output, summary
from cranehil.config import ConfigError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("recover", help=summary("recover"))
    p.add_argument("source", type=Path, metavar="IN.mcap")
    p.add_argument("target", type=Path, nargs="?", metavar="OUT.mcap",
                   help="default: IN-recovered.mcap (with --upgrade: IN-upgraded.mcap)")
    p.add_argument("--upgrade", action="store_true",
                   help="convert a recording of format 1 (a JSON message per frame, cranehil before the "
                        "batched frames) to format 2, once; the frames, attachments and run metadata are kept")
    p.add_argument("--force", action="store_true", help="replace OUT.mcap if it exists (without it an existing "
                                                        "OUT.mcap is refused and left as it is)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if not args.source.exists():
        raise ValueError(f"{args.source}: no such file")
    suffix = "upgraded" if args.upgrade else "recovered"
    target = args.target or args.source.with_name(f"{args.source.stem}-{suffix}.mcap")
    check_output("OUT.mcap", target)
    if target.exists() and not args.force:
        raise ConfigError(f"{target}: exists; write into a new file, or add --force to replace it")
    if args.source.resolve() == target.resolve():
        raise ConfigError(f"{target}: the same file as IN.mcap; write into a new file")
    return _upgrade(args.source, target) if args.upgrade else _recover(args.source, target)


def _recover(source: Path, target: Path) -> int:
    from cranehil.tools.recover import recover

    report = recover(source, target)
    print(f"{target}: {report.messages} messages on {report.channels} channels, {report.attachments} attachments "
          f"recovered (stopped by {report.stopped_by})")
    return 0


def _upgrade(source: Path, target: Path) -> int:
    from cranehil.tools.upgrade import upgrade

    partial = target.with_name(f"{target.name}.partial")
    try:
        report = upgrade(source, partial)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    partial.replace(target)
    print(f"{target}: {report.frames} frames, {report.log_lines} log lines and {report.attachments} attachments "
          f"in recording format 2 (from {source}, format 1)")
    return 0
