"""`cranehil export LOG.mcap --to FILE`: a recording to BLF, ASC, candump log or CSV of decoded signals."""

from __future__ import annotations

import argparse
from pathlib import Path

from cranehil.commands import summary
from cranehil.config import ConfigError
from cranehil.progress import progress
from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.tools.export import export


def add_filters(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bus", dest="buses", action="append", choices=("machine", "rig"), help="only this bus")
    p.add_argument("--message", dest="messages", action="append", metavar="NAME", help="only this DBC message")
    p.add_argument("--start", type=float, help="from this many seconds after the log's first frame")
    p.add_argument("--end", type=float, help="up to this many seconds after the log's first frame")


def selection(args: argparse.Namespace) -> FrameFilter:
    """The filter the options ask for; a message the DBC does not name, a negative start or an end before the
    start is refused (ConfigError) before anything is read or written."""
    from cranehil.dbc.codec import bus_codecs
    known = {name for codec in bus_codecs().values() for name in codec.messages}
    unknown = sorted(set(args.messages or ()) - known)
    if unknown:
        raise ConfigError(f"--message {', '.join(unknown)}: no such message in the DBC files")
    if args.start is not None and not args.start >= 0:
        raise ConfigError(f"--start {args.start:g}: must be 0 s or later")
    if args.end is not None and not args.end > (args.start or 0.0):
        raise ConfigError(f"--end {args.end:g}: must be after --start ({args.start or 0.0:g} s)")
    return FrameFilter(set(args.buses) if args.buses else None, args.start, args.end,
                       set(args.messages) if args.messages else None)


def check_start(frames: LogFrames) -> None:
    """Refuse a `--start` past the end of the recording (nothing would be read), before anything is written or
    sent; a recording without statistics (a recovered one) has no known length and is not checked."""
    start = frames.selection.start_s
    if start is None or frames.summary.statistics is None:
        return
    length = (frames.end_ns - frames.start_ns) / 1e9
    if start > length:
        raise ConfigError(f"--start {start:g}: after the end of {frames.path}, which is {length:.2f} s long")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help=summary("export"))
    p.add_argument("log", type=Path, metavar="LOG.mcap")
    p.add_argument("--to", type=Path, required=True, metavar="FILE", help="x.blf, x.asc, x.log (candump) or x.csv")
    add_filters(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    frames = LogFrames(args.log, selection(args))
    check_start(frames)
    with progress(frames.frame_count or 0, "frame", "export") as bar:
        report = export(frames, args.to, bar.update)
    extra = f", {report.rows} signal rows, {report.undecoded} frames not in the DBC" if args.to.suffix == ".csv" \
        else ""
    print(f"{args.to}: {report.frames} frames{extra}")
    return 0
