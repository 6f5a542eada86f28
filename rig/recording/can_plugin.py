"""`.mcap` as a python-can log format: a writer and a reader registered through python-can's entry points.

With cranehil installed, `can.Logger("x.mcap")`, `can.LogReader("x.mcap")`,
`can_logger -f x.mcap`, `can_player x.mcap` and `can_logconvert` work
unchanged. The writer puts the frames on `/<channel>/frames` (`/can/frames`
when the frame has no channel) in the recorder's raw-frame format 2
(`frame_batch`): frames that follow each other on one channel are batched
over up to `BATCH_NS` of bus time, each batch logged at its first frame's time
stamp, so that the file's order is the order the frames came in. The reader yields the raw
frames of every such channel of any cranehil recording (format 2; format 1
is refused, `cranehil recover --upgrade` converts it) in file order, as
`LogFrames` does, with the bus name as the message's channel.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, BinaryIO

import can
from can.io.generic import BinaryIOMessageWriter, MessageReader
from mcap.writer import CompressionType, Writer

from . import frame_batch
from .log_reader import LogFrames

BATCH_NS = 10_000_000


class McapCanWriter(BinaryIOMessageWriter):
    def __init__(self, file: str | Path | BinaryIO, **kwargs: Any) -> None:
        super().__init__(file, mode="wb")
        self._writer = Writer(self.file, chunk_size=256 * 1024, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="cranehil python-can plugin")
        self._writer.add_metadata(frame_batch.FORMAT_METADATA, {"format": str(frame_batch.FORMAT_VERSION)})
        self._schema = self._writer.register_schema(frame_batch.SCHEMA_NAME, frame_batch.SCHEMA_ENCODING,
                                                    frame_batch.SCHEMA_TEXT)
        self._channels: dict[str, int] = {}
        self._batch: list = []
        self._batch_channel = -1
        self._seq: dict[int, int] = {}
        self._frames: dict[str, int] = {}

    def on_message_received(self, msg: can.Message) -> None:
        name = str(msg.channel) if msg.channel is not None else "can"
        channel = self._channels.get(name)
        if channel is None:
            channel = self._channels[name] = self._writer.register_channel(
                f"/{name}/frames", frame_batch.MESSAGE_ENCODING, self._schema)
        t_ns = round(msg.timestamp * 1e9)
        if self._batch and (channel != self._batch_channel or t_ns - self._batch[0][0] >= BATCH_NS):
            self._write()
        self._batch_channel = channel
        self._batch.append((t_ns, t_ns, frame_batch.can_id(msg.arbitration_id, msg.is_extended_id, msg.is_remote_frame,
                                                           msg.is_error_frame),
                            msg.dlc, bytes(msg.data), frame_batch.fd_flags(msg.is_fd, msg.bitrate_switch,
                                                                           msg.error_state_indicator)))
        self._frames[f"/{name}/frames"] = self._frames.get(f"/{name}/frames", 0) + 1

    def _write(self) -> None:
        batch, channel, self._batch = self._batch, self._batch_channel, []
        seq = self._seq.get(channel, 0)
        self._seq[channel] = seq + 1
        t_ns = max(0, batch[0][0])
        self._writer.add_message(channel, t_ns, frame_batch.encode_batch(t_ns, batch), t_ns, seq)

    def stop(self) -> None:
        if self._batch:
            self._write()
        self._writer.add_metadata(frame_batch.FRAMES_METADATA, {t: str(n) for t, n in self._frames.items()})
        self._writer.finish()
        super().stop()


class McapCanReader(MessageReader):
    def __init__(self, file: str | Path | BinaryIO, **kwargs: Any) -> None:
        """Reads the file by name (`LogFrames`): an open file through its name."""
        name = file if isinstance(file, str | Path) else getattr(file, "name", None)
        if not isinstance(name, str | Path):
            raise ValueError("the .mcap reader reads a file by its name, not a stream without one")
        self._frames = LogFrames(name)

    def __iter__(self):
        return iter(self._frames)

    def stop(self) -> None:
        pass
