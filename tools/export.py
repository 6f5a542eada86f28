"""A recording's frames exported to the formats other tools read: BLF, ASC, candump log (python-can's writers)
and CSV of the decoded signals (one row per signal: time, bus, message, sender address, signal, value).

Frames stream from the MCAP file to the writer; nothing is held in memory. A
frame the DBC cannot decode is left out of the CSV (and counted), never fatal.
The export is written beside the target and renamed over it once whole, so
an error (or Ctrl-C) leaves no partial file and an earlier export in place.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import can

from cranehil.dbc.errors import ProtocolError
from cranehil.rig.recording.log_reader import LogError, LogFrames
from cranehil.runtime.replacing import replacing

FORMATS = {".blf": can.BLFWriter, ".asc": can.ASCWriter, ".log": can.CanutilsLogWriter}


@dataclass
class ExportReport:
    frames: int = 0
    rows: int = 0
    undecoded: int = 0


def export(frames: LogFrames, target: Path, progress: Callable[[int], None] | None = None) -> ExportReport:
    suffix = target.suffix.lower()
    if suffix != ".csv" and suffix not in FORMATS:
        raise LogError(f"{target}: cannot export to {suffix or 'no extension'} "
                       f"(formats: {', '.join(sorted([*FORMATS, '.csv']))})")
    with replacing(target) as part:
        return _csv(frames, part, progress) if suffix == ".csv" else _frames(frames, part, suffix, progress)


def _csv(frames: LogFrames, target: Path, progress: Callable[[int], None] | None) -> ExportReport:
    report = ExportReport()
    with open(target, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["time_s", "bus", "message", "source", "signal", "value"])
        for msg in frames:
            report.frames += 1
            if progress and report.frames % 10000 == 0:
                progress(10000)
            try:
                decoded = frames.codecs[msg.channel].decode(msg.arbitration_id, bytes(msg.data),
                                                            msg.is_extended_id)
            except (ProtocolError, KeyError):
                report.undecoded += 1
                continue
            source = "" if decoded.source is None else decoded.source
            for name, value in decoded.values.items():
                out.writerow([f"{msg.timestamp:.6f}", msg.channel, decoded.name, source, name, value])
                report.rows += 1
    return report


def _frames(frames: LogFrames, target: Path, suffix: str, progress: Callable[[int], None] | None) -> ExportReport:
    report = ExportReport()
    channels = {bus: i for i, bus in enumerate(sorted(set(frames.topics.values())))}
    writer = FORMATS[suffix](str(target))
    try:
        for msg in frames:
            report.frames += 1
            if suffix != ".log":  # BLF and ASC number their channels; a candump log keeps the bus name
                msg.channel = channels[msg.channel]
            writer.on_message_received(msg)
            if progress and report.frames % 10000 == 0:
                progress(10000)
    finally:
        writer.stop()
    return report
