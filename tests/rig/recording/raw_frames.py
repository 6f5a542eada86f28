"""The raw frames of a recording read without cranehil's readers: the official mcap reader, then `json` for
format 1 and `struct` on the layout the format-2 schema publishes, so the tests have an independent reference."""

import json
import struct

import can
from mcap.reader import make_reader

HEADER = struct.Struct("<BBH")   # layout version, data width, reserved


def _format_1(data: bytes, bus: str) -> list[can.Message]:
    d = json.loads(data)
    return [can.Message(timestamp=d["timestamp"], arbitration_id=d["id"], is_extended_id=d["extended"],
                        dlc=d["dlc"], data=bytes.fromhex(d["data"]), is_error_frame=d["error"],
                        is_remote_frame=d["remote"], channel=bus)]


def format_2(data: bytes, bus: str) -> list[can.Message]:
    version, width, _ = HEADER.unpack_from(data)
    assert version == 2 and width in (8, 64)
    record = struct.Struct(f"<dIBBH{width}s")
    out = []
    for t, ident, length, _fd, _, payload in record.iter_unpack(data[HEADER.size:]):
        remote = bool(ident & 0x40000000)
        out.append(can.Message(timestamp=t, arbitration_id=ident & 0x1FFFFFFF, is_extended_id=bool(ident >> 31),
                               is_remote_frame=remote, is_error_frame=bool(ident & 0x20000000), dlc=length,
                               data=b"" if remote else payload[:length], channel=bus))
    return out


def raw_frames(path, topics=("/frames",)) -> list[can.Message]:
    """Every frame on the raw channels whose topic ends with one of `topics`, in file order."""
    out = []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if not channel.topic.endswith(topics) or schema is None:
                continue
            bus = channel.topic.strip("/").split("/")[0]
            read = {"cranehil.CanFrame": _format_1, "cranehil.CanFrameBatch": format_2}[schema.name]
            out.extend(read(message.data, bus))
    return out
