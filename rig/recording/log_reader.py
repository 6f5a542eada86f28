"""The raw frames of a recording, streamed in time order with filters, for the tools that read logs.

Any cranehil MCAP (or one written by `can_logger -f x.mcap`) has one raw-frame
channel per bus; `LogFrames` yields them as `can.Message`s whose channel is the
bus name, without loading the file, filtered by bus, time window (s from the
first frame) and message name (through the DBC). Bad input fails with the file
named: not there, not MCAP, cut short (then `cranehil recover` first).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can
from mcap.exceptions import McapError
from mcap.reader import make_reader

from cranehil.dbc.codec import Codec, bus_codecs
from cranehil.dbc.errors import ProtocolError
from cranehil.rig.recording.frame_json import FRAME_SCHEMA_NAME, RAW_TOPICS, frame_message


class LogError(ValueError):
    """A log that cannot be read, with the file named."""


@dataclass
class FrameFilter:
    buses: set[str] | None = None
    start_s: float | None = None
    end_s: float | None = None
    messages: set[str] | None = None

    def wants_message(self, codec: Codec | None, msg: can.Message) -> bool:
        if self.messages is None:
            return True
        if codec is None:
            return False
        try:
            name = codec.lookup(msg.arbitration_id, msg.is_extended_id).name
        except ProtocolError:
            return False
        return name in self.messages


class LogFrames:
    def __init__(self, path: str | Path, selection: FrameFilter | None = None, *, foreign: bool = True):
        """The recording's raw frames, the foreign ones (`/BUS/foreign`) among them unless `foreign` is False
        (a re-simulation takes only the rig's)."""
        self.path = Path(path)
        self.selection = selection or FrameFilter()
        if not self.path.exists():
            raise LogError(f"{self.path}: no such file")
        self.codecs = bus_codecs()
        with open(self.path, "rb") as f:
            try:
                summary = make_reader(f).get_summary()
            except (McapError, ValueError, OSError) as exc:
                raise LogError(f"{self.path}: not a readable MCAP file ({exc}); if the recording was cut short, "
                               "`cranehil recover` makes it whole") from None
        if summary is None:
            raise LogError(f"{self.path}: no summary, the recording was cut short (run `cranehil recover` first)")
        self.summary = summary
        kinds = RAW_TOPICS if foreign else RAW_TOPICS[:1]
        self.topics = {ch.topic: ch.topic.strip("/").split("/")[0] for ch in summary.channels.values()
                       if ch.topic.endswith(kinds) and summary.schemas[ch.schema_id].name == FRAME_SCHEMA_NAME}
        if not self.topics:
            raise LogError(f"{self.path}: no raw-frame channels (/<bus>/frames) in this MCAP file")
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        self.frame_count = sum(n for cid, n in counts.items() if summary.channels[cid].topic in self.topics)
        self.start_ns = summary.statistics.message_start_time if summary.statistics else 0
        self.end_ns = summary.statistics.message_end_time if summary.statistics else 0
        unknown = (self.selection.buses or set()) - set(self.topics.values())
        if unknown:
            raise LogError(f"{self.path}: no bus {', '.join(sorted(unknown))} in this log "
                           f"(buses: {', '.join(sorted(self.topics.values()))})")

    def __iter__(self) -> Iterator[can.Message]:
        sel = self.selection
        topics = [t for t, bus in self.topics.items() if sel.buses is None or bus in sel.buses]
        start_ns = None if sel.start_s is None else self.start_ns + round(sel.start_s * 1e9)
        end_ns = None if sel.end_s is None else self.start_ns + round(sel.end_s * 1e9)
        with open(self.path, "rb") as f:
            for _, channel, message in make_reader(f).iter_messages(topics=topics, starting_at=start_ns,
                                                                     ending_at=end_ns, log_time_order=True):
                bus = self.topics[channel.topic]
                msg = frame_message(message.data, bus)
                if sel.wants_message(self.codecs.get(bus), msg):
                    yield msg
