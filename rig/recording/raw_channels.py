"""Which channels of a recording hold raw frames, in which format, and how many frames they hold.

Format 2 (`frame_batch`) batches a tick's frames in one binary message;
format 1 wrote one JSON message per frame (schema `cranehil.CanFrame`:
timestamp s, id, extended, dlc, data in hex, error, remote), which
`frame_columns` still parses.
A channel's schema says which it is, so files of both kinds, and python-can
`.mcap` logs of both, read the same; a file whose `cranehil.recording`
metadata names a newer format than this cranehil knows is refused.
"""

from __future__ import annotations

from mcap.records import Schema
from mcap.summary import Summary

from . import frame_batch

RAW_TOPICS = ("/frames", "/foreign")   # how raw-frame channels end: a bus's own frames, and those from outside the rig
FORMATS = {"cranehil.CanFrame": 1, frame_batch.SCHEMA_NAME: 2}   # format 1: a JSON message per frame


def raw_format(schema: Schema | None) -> int | None:
    """The raw-frame format of a channel's schema (1 or 2), or None when it is not a raw-frame schema."""
    return None if schema is None else FORMATS.get(schema.name)


def raw_topics(summary: Summary, foreign: bool = True) -> dict[str, tuple[str, int]]:
    """Raw-frame topics: {topic: (bus, format)}; the foreign ones (`/BUS/foreign`) too unless `foreign` is False."""
    kinds = RAW_TOPICS if foreign else RAW_TOPICS[:1]
    topics = {}
    for ch in summary.channels.values():
        fmt = raw_format(summary.schemas.get(ch.schema_id))
        if fmt is not None and ch.topic.endswith(kinds):
            topics[ch.topic] = (ch.topic.strip("/").split("/")[0], fmt)
    return topics


def newer_format(metadata: dict[str, dict[str, str]]) -> str | None:
    """The recording format the file's metadata names, when this cranehil cannot read it; else None."""
    fmt = metadata.get(frame_batch.FORMAT_METADATA, {}).get("format", "1")
    return None if fmt.isdigit() and int(fmt) <= frame_batch.FORMAT_VERSION else fmt


def frame_count(summary: Summary, metadata: dict[str, dict[str, str]],
                topics: dict[str, tuple[str, int]]) -> int | None:
    """How many frames the raw topics hold: format 1's from the statistics (a message a frame), format 2's from
    the counts the writer put in the `cranehil.frames` metadata at the end; None when a batched topic has none
    (a recovered file)."""
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    written = metadata.get(frame_batch.FRAMES_METADATA, {})
    total = 0
    for cid, channel in summary.channels.items():
        if channel.topic not in topics:
            continue
        if topics[channel.topic][1] == 1:
            total += counts.get(cid, 0)
        elif channel.topic in written:
            total += int(written[channel.topic])
        elif counts.get(cid, 0):
            return None
    return total
