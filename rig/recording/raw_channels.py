"""Which channels of a recording hold raw frames, and how many frames they hold; which recordings are not readable.

Format 2 (`frame_batch`) batches a tick's frames in one binary message, the
only format read. Format 1 wrote one JSON message per frame (schema
`cranehil.CanFrame`: timestamp s, id, extended, dlc, data in hex, error,
remote); such a file is refused with the one-time conversion named
(`cranehil recover --upgrade`, `tools.upgrade`), as is one whose
`cranehil.recording` metadata names a newer format than this cranehil knows.
"""

from __future__ import annotations

from mcap.records import Schema
from mcap.summary import Summary

from . import frame_batch

RAW_TOPICS = ("/frames", "/foreign")   # how raw-frame channels end: a bus's own frames, and those from outside the rig
FORMAT_1_SCHEMA = "cranehil.CanFrame"   # format 1's raw-frame schema: a JSON message per frame


def is_raw(schema: Schema | None) -> bool:
    """Whether a channel's schema is the raw-frame batch's (format 2)."""
    return schema is not None and schema.name == frame_batch.SCHEMA_NAME


def raw_topics(summary: Summary, foreign: bool = True) -> dict[str, str]:
    """Raw-frame topics: {topic: bus}; the foreign ones (`/BUS/foreign`) too unless `foreign` is False."""
    kinds = RAW_TOPICS if foreign else RAW_TOPICS[:1]
    return {ch.topic: ch.topic.strip("/").split("/")[0] for ch in summary.channels.values()
            if is_raw(summary.schemas.get(ch.schema_id)) and ch.topic.endswith(kinds)}


def unreadable_format(summary: Summary, metadata: dict[str, dict[str, str]]) -> str | None:
    """Why this cranehil cannot read the file's frames (format 1, or newer than it knows), or None."""
    fmt = metadata.get(frame_batch.FORMAT_METADATA, {}).get("format")
    if fmt is None and any(s.name == FORMAT_1_SCHEMA for s in summary.schemas.values()):
        return ("recording format 1 (a JSON message per frame), which this cranehil reads only to upgrade: "
                "`cranehil recover --upgrade FILE` writes its format-2 copy, once")
    if fmt is not None and not (fmt.isdigit() and int(fmt) <= frame_batch.FORMAT_VERSION):
        return f"recording format {fmt!r}, newer than this cranehil reads (up to {frame_batch.FORMAT_VERSION}); " \
               "update cranehil"
    return None


def frame_count(summary: Summary, metadata: dict[str, dict[str, str]], topics: dict[str, str]) -> int | None:
    """How many frames the raw topics hold, from the counts the writer put in the `cranehil.frames` metadata at
    the end; None when a topic with messages has none (a recovered file)."""
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    written = metadata.get(frame_batch.FRAMES_METADATA, {})
    total = 0
    for cid, channel in summary.channels.items():
        if channel.topic not in topics:
            continue
        if channel.topic in written:
            total += int(written[channel.topic])
        elif counts.get(cid, 0):
            return None
    return total
