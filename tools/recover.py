"""Recovering an MCAP file that was cut short (the recorder killed, the disk full).

Reads the records one by one with the mcap library's stream reader until the
data ends or stops making sense, and writes a whole new file with every
schema, channel, message, attachment and metadata record found before that
point. What follows the last complete chunk is lost. A file that does not
start with the MCAP magic (empty, text, another format) is refused before
anything is written.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import zstandard
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer


@dataclass
class RecoveryReport:
    messages: int
    channels: int
    attachments: int
    stopped_by: str


MAGIC = b"\x89MCAP0\r\n"


def recover(source: str | Path, target: str | Path) -> RecoveryReport:
    source, target = Path(source), Path(target)
    if source.resolve() == target.resolve():
        raise ValueError(f"{source}: recover into a new file, not over the damaged one")
    with open(source, "rb") as f:
        head = f.read(len(MAGIC))
    if head != MAGIC:
        raise ValueError(f"{source}: not an MCAP file (it does not start with the MCAP magic"
                         f"{'; it is empty' if not head else ''}): nothing to recover")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    counts = {"messages": 0, "attachments": 0}
    stopped_by = "end of file"
    with open(source, "rb") as src, open(target, "wb") as dst:
        writer = Writer(dst, compression=CompressionType.ZSTD)
        writer.start(profile="", library="cranehil recover")
        try:
            for record in StreamReader(src, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                elif isinstance(record, Channel):
                    if record.id not in channels:
                        channels[record.id] = writer.register_channel(record.topic, record.message_encoding,
                                                                      schemas.get(record.schema_id, 0),
                                                                      record.metadata)
                elif isinstance(record, Message) and record.channel_id in channels:
                    writer.add_message(channels[record.channel_id], record.log_time, record.data,
                                       record.publish_time, record.sequence)
                    counts["messages"] += 1
                elif isinstance(record, Attachment):
                    writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                          record.data)
                    counts["attachments"] += 1
                elif isinstance(record, Metadata):
                    writer.add_metadata(record.name, record.metadata)
        except (McapError, EOFError, ValueError, OSError, struct.error, zstandard.ZstdError) as exc:
            stopped_by = f"{type(exc).__name__}: {exc}"
        writer.finish()
    return RecoveryReport(counts["messages"], len(channels), counts["attachments"], stopped_by)
