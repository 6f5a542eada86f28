"""Upgrading a recording of format 1 (a JSON message per frame) to format 2 (binary frame batches), once.

Format 1 files (cranehil before the `cranehil.recording` metadata) are read
here and nowhere else, with the official mcap reader and `json`: slow, but
done once a file. The frames go through the recorder's own writer
(`mcap_layout.Recording`), so the new file is laid out as a run recorded
today (raw batches, `/<bus>/signals` decoded with the DBC files attached to
the recording, `/faults`, `/log`), with every attachment and the run's
metadata kept and two keys added to it: `upgraded_from` (the old file's name)
and `upgraded_by` (this cranehil). Every frame is kept with its log time and
bus time stamp exactly; a bus's frames of one log time are put in identifier
order, as the recorder writes them now (format 1 kept their arrival order).
Format 1 had no CAN FD flags, so none are set. A frame whose JSON is malformed is left out with a warning,
as format 1's reader left it out.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from cranehil.dbc.codec import Codec, bus_codecs
from cranehil.dbc.parse_cache import parse_dbc
from cranehil.rig.recording import frame_batch
from cranehil.rig.recording.mcap_layout import BUS_ORDER, Attachment, Entry, Recording, foreign_bus
from cranehil.rig.recording.raw_channels import FORMAT_1_SCHEMA, RAW_TOPICS

DBC_ATTACHMENTS = {"machine": "crane.dbc", "rig": "rig.dbc"}
log = logging.getLogger(__name__)


@dataclass
class UpgradeReport:
    frames: int
    log_lines: int
    attachments: int


class UpgradeError(ValueError):
    """A file that cannot be upgraded, named."""


def upgrade(source: str | Path, target: str | Path) -> UpgradeReport:
    """Write `target`, the format-2 copy of the format-1 recording `source` (which is only read)."""
    source, target = Path(source), Path(target)
    with open(source, "rb") as f:
        reader = make_reader(f)
        try:
            summary = reader.get_summary()
        except (McapError, ValueError, OSError) as exc:
            raise UpgradeError(f"{source}: not a readable MCAP file ({exc}); if the recording was cut short, "
                               "`cranehil recover` it first, then upgrade what it recovered") from None
        if summary is None:
            raise UpgradeError(f"{source}: no summary, the recording was cut short (`cranehil recover` it first)")
        metadata = {r.name: r.metadata for r in reader.iter_metadata()}
        fmt = metadata.get(frame_batch.FORMAT_METADATA, {}).get("format", "1")
        if fmt != "1":
            raise UpgradeError(f"{source}: recording format {fmt}, not 1: nothing to upgrade")
        if not any(s.name == FORMAT_1_SCHEMA for s in summary.schemas.values()):
            raise UpgradeError(f"{source}: no format-1 raw-frame channels ({FORMAT_1_SCHEMA}) in this MCAP file")
        attachments = [Attachment(a.name, a.media_type, a.data) for a in reader.iter_attachments()]
        run = {**metadata.get("run", {}), "upgraded_from": source.name,
               "upgraded_by": f"cranehil recover --upgrade (format 1 to {frame_batch.FORMAT_VERSION})"}
        faults = [json.loads(m.data) for _, ch, m in reader.iter_messages(topics=["/faults"])]
        with open(target, "wb") as out:
            recording = Recording(_recorded_codecs(attachments), out, name=str(target), attachments=attachments,
                                  metadata=run, sim_time=False, faults=faults, decode_notes=False)
            frames, lines = _copy(reader, recording)
            recording.close()
    if recording.error is not None:
        raise recording.error
    return UpgradeReport(frames, lines, len(attachments))


def _recorded_codecs(attachments: list[Attachment]) -> dict[str, Codec]:
    """The codecs of the DBC files the recording carries (the current ones for a bus whose file it lacks)."""
    attached = {a.name: a.data for a in attachments}
    return {bus: Codec(parse_dbc(attached[DBC_ATTACHMENTS[bus]]), bus) if DBC_ATTACHMENTS[bus] in attached
            else codec for bus, codec in bus_codecs().items()}


def _copy(reader, recording: Recording) -> tuple[int, int]:
    """The raw frames, a log time's at a time, and the /log lines as they were; (frames, log lines)."""
    frames = lines = 0
    tick: list[Entry] = []
    for time_ns, entry, line in _records(reader):
        if tick and time_ns != tick[0][0]:
            recording.write(tick, tick[0][0] / 1e9)
            tick = []
        if entry is not None:
            tick.append(entry)
            frames += 1
        else:
            recording.log_line(line, time_ns)
            lines += 1
    if tick:
        recording.write(tick, tick[0][0] / 1e9)
    return frames, lines


def _records(reader) -> Iterator[tuple[int, Entry | None, bytes | None]]:
    """(log time, a raw frame's entry or None, a /log line or None), in log-time order."""
    arrival = 0
    for schema, channel, message in reader.iter_messages(log_time_order=True):
        if channel.topic == "/log":
            yield message.log_time, None, message.data
        elif schema is not None and schema.name == FORMAT_1_SCHEMA and channel.topic.endswith(RAW_TOPICS):
            bus = channel.topic.strip("/").split("/")[0]
            if channel.topic.endswith("/foreign"):
                bus = foreign_bus(bus)
            try:
                frame = json.loads(message.data)
                entry = (message.log_time, BUS_ORDER.get(bus, len(BUS_ORDER)), int(frame["id"]), arrival, bus,
                         bool(frame["extended"]), bool(frame["remote"]), bool(frame["error"]), int(frame["dlc"]),
                         bytes.fromhex(frame["data"]), float(frame["timestamp"]))
            except (ValueError, KeyError, TypeError):   # format 1's readers left a malformed frame out: so does this
                log.warning("%s: a malformed format-1 frame at %d ns left out", channel.topic, message.log_time)
                continue
            yield message.log_time, entry, None
            arrival += 1
