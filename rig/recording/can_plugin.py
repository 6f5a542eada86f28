"""`.mcap` as a python-can log format: a writer and a reader registered through python-can's entry points.

With cranehil installed, `can.Logger("x.mcap")`, `can.LogReader("x.mcap")`,
`can_logger -f x.mcap`, `can_player x.mcap` and `can_logconvert` work
unchanged. The writer puts each frame on `/<channel>/frames` (`/can/frames`
when the frame has no channel) in the recorder's raw-frame format; the reader
yields the raw frames of every such channel of any cranehil recording, in
log-time order, with the bus name as the message's channel.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, BinaryIO

import can
from can.io.generic import BinaryIOMessageWriter, MessageReader
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from .frame_json import FRAME_SCHEMA, FRAME_SCHEMA_NAME, RAW_TOPICS, frame_json, frame_message


class McapCanWriter(BinaryIOMessageWriter):
    def __init__(self, file: str | Path | BinaryIO, **kwargs: Any) -> None:
        super().__init__(file, mode="wb")
        self._writer = Writer(self.file, chunk_size=256 * 1024, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="cranehil python-can plugin")
        self._schema = self._writer.register_schema(FRAME_SCHEMA_NAME, "jsonschema", json.dumps(FRAME_SCHEMA).encode())
        self._channels: dict[str, int] = {}
        self._seq: dict[int, int] = {}

    def on_message_received(self, msg: can.Message) -> None:
        name = str(msg.channel) if msg.channel is not None else "can"
        channel = self._channels.get(name)
        if channel is None:
            channel = self._channels[name] = self._writer.register_channel(f"/{name}/frames", "json", self._schema)
        seq = self._seq.get(channel, 0)
        self._seq[channel] = seq + 1
        t_ns = max(0, round(msg.timestamp * 1e9))
        self._writer.add_message(channel, t_ns, frame_json(msg, msg.timestamp), t_ns, seq)

    def stop(self) -> None:
        self._writer.finish()
        super().stop()


class McapCanReader(MessageReader):
    def __init__(self, file: str | Path | BinaryIO, **kwargs: Any) -> None:
        self._owned = isinstance(file, str | Path)
        self.file = open(file, "rb") if self._owned else file  # noqa: SIM115 - closed in stop()

    def __iter__(self):
        reader = make_reader(self.file)
        summary = reader.get_summary()
        if summary is None:
            raise ValueError(f"{getattr(self.file, 'name', 'mcap')}: no summary (run `cranehil recover` first)")
        topics = [ch.topic for ch in summary.channels.values()
                  if ch.topic.endswith(RAW_TOPICS) and summary.schemas[ch.schema_id].name == FRAME_SCHEMA_NAME]
        for _, channel, message in reader.iter_messages(topics=topics, log_time_order=True):
            yield frame_message(message.data, channel.topic.strip("/").split("/")[0])

    def stop(self) -> None:
        if self._owned:
            self.file.close()
