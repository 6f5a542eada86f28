"""One run's MCAP file: the recorder's frame entries in, raw and decoded channels out (and foreign frames, not the
rig's, on a raw channel of their own per bus).

Channels: `/<bus>/frames` holds the raw frames, a binary batch per tick
(`frame_batch`, recording format 2); `/<bus>/signals` the same tick's
messages decoded through the DBC, one JSON object with a member per message
(`signals_json`), so Foxglove plots them directly; plant truth and
controller internals are among them (PlantTool, ControllerStatus, ...);
`/log` holds protocol errors. The DBC
files and configs are attachments; versions, seed and git revision are
metadata. Entries are plain tuples (`Entry`), so they cross to a writer
process cheaply; each batch is written in (log time, bus, identifier, arrival)
order, the order bus arbitration gives a tick's frames. Chunked,
zstd-compressed. A write error (a full disk) stops the recording with a
`RecordingError` held on `error`; what was written before is kept.
"""

from __future__ import annotations

import contextlib
import json
from dataclasses import dataclass
from typing import BinaryIO

from mcap.writer import CompressionType

from cranehil.dbc.codec import Codec
from cranehil.dbc.errors import ProtocolError
from cranehil.runtime.can_errors import classify
from cranehil.runtime.strict_json import finite

from . import frame_batch, signals_json
from .batch_writer import BatchWriter

FAULT_SCHEMA = {
    "title": "cranehil.Fault",
    "type": "object",
    "properties": {"index": {"type": "integer"}, "kind": {"type": "string"}, "target": {"type": "string"},
                   "start_s": {"type": "number"}, "end_s": {"type": ["number", "null"]},
                   "params": {"type": "object"}},
}
LOG_SCHEMA = {
    "title": "cranehil.Log",
    "type": "object",
    "properties": {"level": {"type": "string"}, "name": {"type": "string"}, "message": {"type": "string"}},
}
BUS_ORDER = {"machine": 0, "rig": 1, "machine/foreign": 2, "rig/foreign": 3}   # a tick's order, by entries' bus
CHUNK_SIZE_B = 256 * 1024

#: (log time ns, bus order, identifier, arrival number, bus, extended, remote, error, DLC, data, bus timestamp s);
#: the bus of a foreign frame (not the rig's) is `foreign_bus(bus)`
Entry = tuple[int, int, int, int, str, bool, bool, bool, int, bytes, float]
FOREIGN = "/foreign"


def foreign_bus(bus: str) -> str:
    """The entries' bus name of frames on `bus` that are not the rig's: raw channel /BUS/foreign."""
    return bus + FOREIGN


def _json(payload: dict) -> bytes:
    return json.dumps(payload, separators=(",", ":")).encode()


@dataclass(frozen=True)
class Attachment:
    name: str
    media_type: str
    data: bytes


class RecordingError(RuntimeError):
    """The recording had to stop (a full disk, a write error); what was written before is kept."""


class Recording:
    def __init__(self, codecs: dict[str, Codec], stream: BinaryIO, *, name: str, attachments: list[Attachment],
                 metadata: dict[str, str], sim_time: bool = True, close_stream: bool = True,
                 faults: list[dict] | None = None, decode_notes: bool = True):
        """Starts the file on `stream` (closed at the end when `close_stream`); `name` is what errors call it.
        With `sim_time` the raw frames' timestamps are their log times (simulated), else their bus timestamps.
        `faults` go on their own channel `/faults`, each a message at its start (kind, target, start, end).
        With `decode_notes` a frame the DBC does not know, and an error frame, get a line on /log (without:
        the lines come from elsewhere, `log_line`)."""
        self.codecs = codecs
        self.name = name
        self.sim_time = sim_time
        self._stream = stream
        self._close_stream = close_stream
        self.error: RecordingError | None = None
        self._unknown_logged: set[tuple[str, int]] = set()
        self._decode_notes = decode_notes
        self._seq: dict[int, int] = {}
        self._frames: dict[str, int] = {}   # raw frames written, by entries' bus name
        self._closed = False
        self.writer = BatchWriter(stream, chunk_size=CHUNK_SIZE_B, compression=CompressionType.ZSTD)
        try:
            self._start(attachments, metadata, faults or [])
        except OSError as exc:
            self._stopped(exc, "could not start the file")

    def _start(self, attachments: list[Attachment], metadata: dict[str, str], faults: list[dict]) -> None:
        w = self.writer
        w.start(profile="", library="cranehil")
        frame_schema = w.register_schema(frame_batch.SCHEMA_NAME, frame_batch.SCHEMA_ENCODING,
                                         frame_batch.SCHEMA_TEXT)
        self._topics = {bus: f"/{bus}/frames" for bus in self.codecs}
        self._topics.update({foreign_bus(bus): f"/{foreign_bus(bus)}" for bus in self.codecs})
        self._raw = {bus: w.register_channel(topic, frame_batch.MESSAGE_ENCODING, frame_schema)
                     for bus, topic in self._topics.items()}
        log_schema = w.register_schema("cranehil.Log", "jsonschema", json.dumps(LOG_SCHEMA).encode())
        self._log = w.register_channel("/log", "json", log_schema)
        self._signals: dict[str, int] = {}
        for bus, codec in self.codecs.items():
            sid = w.register_schema(f"cranehil.{bus}.signals", "jsonschema",
                                    json.dumps(signals_json.bus_schema(bus, codec)).encode())
            self._signals[bus] = w.register_channel(f"/{bus}/{signals_json.TOPIC}", "json", sid)
        self._serializers = {(bus, spec.name): signals_json.values_serializer(spec)
                             for bus, codec in self.codecs.items() for spec in codec.messages.values()}
        fault_schema = w.register_schema("cranehil.Fault", "jsonschema", json.dumps(FAULT_SCHEMA).encode())
        fault_channel = w.register_channel("/faults", "json", fault_schema)
        for n, fault in enumerate(faults):
            w.add_messages(round(fault["start_s"] * 1e9), [(fault_channel, n, _json(finite(fault)))])
        for a in attachments:
            w.add_attachment(0, 0, a.name, a.media_type, a.data)
        w.add_metadata(frame_batch.FORMAT_METADATA, {"format": str(frame_batch.FORMAT_VERSION)})
        w.add_metadata("run", metadata)

    def _stopped(self, exc: OSError, what: str) -> None:
        self.error = RecordingError(f"{self.name}: {what}: {exc.strerror or exc}; what was written before is kept "
                                    f"(`cranehil recover` makes the file whole)")

    def write(self, entries: list[Entry], now_s: float) -> None:
        """Write a batch of entries (received up to `now_s`), raw and decoded; dropped once the recording stopped."""
        if self.error is not None:
            return
        try:
            self._write(entries)
        except OSError as exc:
            self._stopped(exc, f"recording stopped at t = {now_s:.2f} s")

    def note(self, text: str, time_ns: int) -> None:
        """A warning on /log at `time_ns` (frames the interface refused: they are in no raw channel)."""
        if self.error is None:
            try:
                self.writer.add_messages(time_ns, [self._log_line(text)])
            except OSError as exc:
                self._stopped(exc, f"recording stopped at t = {time_ns / 1e9:.2f} s")

    def log_line(self, line: bytes, time_ns: int) -> None:
        """A /log message as it is (a `cranehil.Log` JSON object) at `time_ns`."""
        if self.error is None:
            try:
                self.writer.add_messages(time_ns, [(self._log, self._next(self._log), line)])
            except OSError as exc:
                self._stopped(exc, f"recording stopped at t = {time_ns / 1e9:.2f} s")

    def flush(self, now_s: float) -> None:
        """Finish the open chunk, so that a killed recorder loses nothing before it."""
        if self.error is not None:
            return
        try:
            self.writer.flush()
        except OSError as exc:
            self._stopped(exc, f"recording stopped at t = {now_s:.2f} s")

    def poll(self) -> RecordingError | None:
        """Why the recording stopped, or None."""
        return self.error

    def _write(self, entries: list[Entry]) -> None:
        entries.sort(key=lambda e: e[:4])
        group: list[tuple[int, int, bytes]] = []   # the messages of one log time
        batch: list[frame_batch.Frame] = []   # the raw frames of one bus at that time
        members: list[tuple[str, bytes]] = []   # and their decoded messages
        group_ns, batch_bus = None, None
        for time_ns, _, arb_id, _, bus, ext, remote, error, dlc, data, timestamp in entries:
            if time_ns != group_ns or bus != batch_bus:
                self._end_bus(group, group_ns, batch_bus, batch, members)
                batch, members, batch_bus = [], [], bus
            if time_ns != group_ns:
                if group:
                    self.writer.add_messages(group_ns, group)
                group, group_ns = [], time_ns
            batch.append((time_ns, time_ns if self.sim_time else round(timestamp * 1e9),
                          frame_batch.can_id(arb_id, ext, remote, error), dlc, data, 0))
            if error and self._decode_notes:   # raw on the bus's channel, and what it says on /log
                group.append(self._log_line(f"{bus}: error frame: {classify(arb_id, data).describe()}"))
            elif not (error or remote or bus not in self.codecs):   # a foreign frame is kept raw only
                self._decode(group, members, bus, arb_id, data, ext)
        self._end_bus(group, group_ns, batch_bus, batch, members)
        if group:
            self.writer.add_messages(group_ns, group)

    def _next(self, channel: int) -> int:
        n = self._seq.get(channel, 0)
        self._seq[channel] = n + 1
        return n

    def _end_bus(self, group: list[tuple[int, int, bytes]], time_ns: int | None, bus: str | None,
                 batch: list[frame_batch.Frame], members: list[tuple[str, bytes]]) -> None:
        """One bus's tick: its decoded messages on /BUS/signals, its frames as one raw-frame message."""
        if members:
            signals = self._signals[bus]
            group.extend((signals, self._next(signals), obj) for obj in signals_json.tick_objects(members))
        if batch:
            raw = self._raw[bus]
            group.append((raw, self._next(raw), frame_batch.encode_batch(time_ns, batch)))
            self._frames[bus] = self._frames.get(bus, 0) + len(batch)

    def _decode(self, group: list[tuple[int, int, bytes]], members: list[tuple[str, bytes]], bus: str,
                arb_id: int, data: bytes, ext: bool) -> None:
        try:
            decoded = self.codecs[bus].decode(arb_id, data, ext)
        except ProtocolError as exc:
            if self._decode_notes and (bus, arb_id) not in self._unknown_logged:
                self._unknown_logged.add((bus, arb_id))
                group.append(self._log_line(f"{bus}: {exc}"))
            return
        members.append((decoded.name, self._serializers[(bus, decoded.name)](decoded.source, decoded.values)))

    def _log_line(self, text: str) -> tuple[int, int, bytes]:
        return self._log, self._next(self._log), _json({"level": "warning", "name": "Recorder", "message": text})

    def close(self) -> None:
        """Finish the file (summary, indexes) unless the recording stopped; close the stream."""
        if self._closed:
            return
        self._closed = True
        try:
            if self.error is None:
                self.writer.add_metadata(frame_batch.FRAMES_METADATA, {
                    self._topics[bus]: str(n) for bus, n in self._frames.items()})
                self.writer.finish()
        except OSError as exc:
            self.error = RecordingError(f"{self.name}: could not finish the file: {exc.strerror or exc}; "
                                        f"`cranehil recover` makes it whole")
        finally:
            if self._close_stream:
                with contextlib.suppress(OSError):  # what could be written is on disk; self.error says the rest
                    self._stream.close()
