"""The recorder node: every frame of both buses, decoded, into one MCAP file.

Channels: `/<bus>/frames` holds the raw frames (id, extended flag, DLC, data,
error/remote flags, bus timestamp); `/<bus>/<Message>` holds the decoded
signals of each DBC message, with a JSON schema generated from the DBC, so
Foxglove plots them directly; plant truth and controller internals are among
them (PlantTool, ControllerStatus, ...); `/log` holds protocol errors. The DBC
files and configs are attachments; versions, seed and git revision are
metadata. The lockstep clock's frames (Tick, TickAck_*) are not recorded:
they exist only where nodes run in other processes, and leaving them out
makes a run record the same in any layout. Frames are logged at the time the
recorder received them (in lockstep: the simulated time of the tick after the
one they were sent in; its own frames at the tick it sent them) and, within a
tick, in (bus, identifier, arrival) order, the order bus arbitration gives
them; so a lockstep run gives the same file in any process layout. Chunked,
zstd-compressed.
"""

from __future__ import annotations

import contextlib
import json
import operator
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import can
from mcap.writer import CompressionType

from cranehil.dbc.codec import Codec, MessageSpec
from cranehil.dbc.errors import ProtocolError
from cranehil.runtime.node import Node

from .mcap_batch_writer import BatchWriter
from .mcap_frames import FRAME_SCHEMA, FRAME_SCHEMA_NAME, frame_json

LOG_SCHEMA = {
    "title": "cranehil.Log",
    "type": "object",
    "properties": {"level": {"type": "string"}, "name": {"type": "string"}, "message": {"type": "string"}},
}
BUS_ORDER = {"machine": 0, "rig": 1}


def _json(payload: dict) -> bytes:
    return json.dumps(payload, separators=(",", ":")).encode()


def values_serializer(spec: MessageSpec) -> Callable[[int | None, dict[str, float]], bytes]:
    """JSON for a decoded message; a fixed template unless the signals present depend on a multiplexer."""
    if spec.multiplexer is not None:
        return lambda source, values: _json({"source": source, **values})
    names = [s.name for s in spec.signals]
    template = '{"source":%s,' + ",".join(f'"{n}":%r' for n in names) + "}"
    pick = operator.itemgetter(*names)
    if len(names) == 1:
        return lambda source, values: (template % ("null" if source is None else source, pick(values))).encode()
    return lambda source, values: (template % ("null" if source is None else source, *pick(values))).encode()


def message_schema(bus: str, spec: MessageSpec) -> dict:
    props: dict = {"source": {"type": ["integer", "null"], "description": "sender's J1939 source address"}}
    for s in spec.signals:
        desc = s.comment + (f" [{s.unit}]" if s.unit else "")
        if s.choices:
            desc += " (" + ", ".join(f"{k} {v}" for k, v in sorted(s.choices.items())) + ")"
        props[s.name] = {"type": "number", "description": desc}
    return {"title": f"cranehil.{bus}.{spec.name}", "type": "object", "properties": props}


@dataclass(frozen=True)
class Attachment:
    name: str
    media_type: str
    data: bytes


class RecordingError(RuntimeError):
    """The recording had to stop (a full disk, a write error); what was written before is kept."""


FLUSH_EVERY_S = 1.0  # finish a chunk at least this often, so a killed recorder loses at most about a second


class RecorderNode(Node):
    period_s = 0.01

    def __init__(self, codecs: dict[str, Codec], output: str | Path | BinaryIO, *,
                 attachments: list[Attachment], metadata: dict[str, str], sim_time: bool = True):
        super().__init__("Recorder", codecs)
        self.sim_time = sim_time
        self.path = output if isinstance(output, str | Path) else None
        self._stream = open(output, "wb") if self.path else output  # noqa: SIM115 - closed in close()
        self.writer = BatchWriter(self._stream, chunk_size=256 * 1024, compression=CompressionType.ZSTD)
        self.writer.start(profile="", library="cranehil")
        self._frame_schema = self.writer.register_schema(FRAME_SCHEMA_NAME, "jsonschema",
                                                         json.dumps(FRAME_SCHEMA).encode())
        self._raw = {bus: self.writer.register_channel(f"/{bus}/frames", "json", self._frame_schema) for bus in codecs}
        log_schema = self.writer.register_schema("cranehil.Log", "jsonschema", json.dumps(LOG_SCHEMA).encode())
        self._log = self.writer.register_channel("/log", "json", log_schema)
        self._decoded: dict[tuple[str, str], tuple[int, Callable]] = {}
        for bus, codec in codecs.items():
            for spec in codec.messages.values():
                sid = self.writer.register_schema(f"cranehil.{bus}.{spec.name}", "jsonschema",
                                                  json.dumps(message_schema(bus, spec)).encode())
                channel = self.writer.register_channel(f"/{bus}/{spec.name}", "json", sid)
                self._decoded[(bus, spec.name)] = (channel, values_serializer(spec))
        self._seq: dict[int, int] = {}
        self._clock_ids = {(bus, spec.frame_id) for bus, codec in codecs.items() for spec in codec.messages.values()
                           if not spec.is_extended and (spec.name == "Tick" or spec.name.startswith("TickAck_"))}
        for a in attachments:
            self.writer.add_attachment(0, 0, a.name, a.media_type, a.data)
        self.writer.add_metadata("run", metadata)
        self._batch: list[tuple[int, int, int, int, str, can.Message]] = []
        self._arrival = 0
        self.frames = {bus: 0 for bus in codecs}
        self.decode_errors = 0
        self._unknown_logged: set[tuple[str, int]] = set()
        self._closed = False
        self._last_flush = 0.0
        self.error: RecordingError | None = None

    def handle_frame(self, bus: str, msg: can.Message) -> None:
        if not msg.is_extended_id and (bus, msg.arbitration_id) in self._clock_ids:
            return
        self._arrival += 1
        self._batch.append((round(self.now * 1e9), BUS_ORDER.get(bus, 9), msg.arbitration_id, self._arrival, bus, msg))

    def on_sent(self, bus: str, msg: can.Message) -> None:
        self.handle_frame(bus, msg)

    def step(self, now: float) -> None:
        if self.error is not None:
            self._batch.clear()
            return
        try:
            self.flush_batch()
            if now - self._last_flush >= FLUSH_EVERY_S:
                self.writer.flush()
                self._last_flush = now
        except OSError as exc:
            self.error = RecordingError(f"{self.path or 'recording'}: recording stopped at t = {now:.2f} s: "
                                        f"{exc.strerror or exc}; what was written before is kept "
                                        f"(`cranehil recover` makes the file whole)")
            self._batch.clear()

    def _write(self, channel: int, time_ns: int, payload: bytes) -> None:
        seq = self._seq.get(channel, 0)
        self._seq[channel] = seq + 1
        self.writer.add_message(channel, time_ns, payload, time_ns, seq)

    def _log_line(self, time_ns: int, level: str, text: str) -> None:
        self._write(self._log, time_ns, _json({"level": level, "name": self.name, "message": text}))

    def flush_batch(self) -> None:
        """Write the frames received since the last step, raw and decoded, one add per log time."""
        batch, self._batch = self._batch, []
        batch.sort(key=lambda e: e[:4])
        seq = self._seq
        group: list[tuple[int, int, bytes]] = []
        group_ns = None
        for time_ns, _, _, _, bus, msg in batch:
            if time_ns != group_ns:
                if group:
                    self.writer.add_messages(group_ns, group)
                group, group_ns = [], time_ns
            self.frames[bus] += 1
            raw = self._raw[bus]
            n = seq.get(raw, 0)
            seq[raw] = n + 1
            group.append((raw, n, frame_json(msg, time_ns / 1e9 if self.sim_time else msg.timestamp)))
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            try:
                decoded = self.codecs[bus].decode(msg.arbitration_id, bytes(msg.data), msg.is_extended_id)
            except ProtocolError as exc:
                self.decode_errors += 1
                key = (bus, msg.arbitration_id)
                if key not in self._unknown_logged:
                    self._unknown_logged.add(key)
                    self._log_line(time_ns, "warning", f"{bus}: {exc}")
                continue
            channel, serialize = self._decoded[(bus, decoded.name)]
            n = seq.get(channel, 0)
            seq[channel] = n + 1
            group.append((channel, n, serialize(decoded.source, decoded.values)))
        if group:
            self.writer.add_messages(group_ns, group)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if self.error is None:
                self.flush_batch()
                self.writer.finish()
        except OSError as exc:
            self.error = RecordingError(f"{self.path or 'recording'}: could not finish the file: "
                                        f"{exc.strerror or exc}; `cranehil recover` makes it whole")
        finally:
            if self.path:
                with contextlib.suppress(OSError):  # what could be written is on disk; self.error says the rest
                    self._stream.close()
