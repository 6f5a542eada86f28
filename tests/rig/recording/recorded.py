"""A recording read without cranehil's readers, so the tests have an independent reference: the official mcap
reader, then for raw frames `json` (format 1) or `struct` on the layout the format-2 schema publishes, and for
decoded messages their members of `/<bus>/signals`."""

import json
import struct

import can
from mcap.reader import make_reader

HEADER = struct.Struct("<BBHI")   # layout version, data width, reserved, frames


def _format_1(data: bytes, bus: str) -> list[can.Message]:
    d = json.loads(data)
    return [can.Message(timestamp=d["timestamp"], arbitration_id=d["id"], is_extended_id=d["extended"],
                        dlc=d["dlc"], data=bytes.fromhex(d["data"]), is_error_frame=d["error"],
                        is_remote_frame=d["remote"], channel=bus)]


def format_2(data: bytes, bus: str, log_time_ns: int) -> list[can.Message]:
    version, width, _, n = HEADER.unpack_from(data)
    assert version == 2 and width in (8, 64)
    p = HEADER.size
    logged = struct.unpack_from(f"<{n}q", data, p)
    stamps = struct.unpack_from(f"<{n}q", data, p + 8 * n)
    idents = struct.unpack_from(f"<{n}I", data, p + 16 * n)
    lengths = data[p + 20 * n:p + 21 * n]
    flags = data[p + 21 * n:p + 22 * n]
    payload = data[p + 22 * n:]
    assert len(payload) == width * n
    out = []
    for k in range(n):
        ident, length = idents[k], lengths[k]
        remote = bool(ident & 0x40000000)
        out.append(can.Message(timestamp=(log_time_ns + logged[k] + stamps[k]) / 1e9,
                               arbitration_id=ident & 0x1FFFFFFF, is_extended_id=bool(ident >> 31),
                               is_remote_frame=remote, is_error_frame=bool(ident & 0x20000000), dlc=length,
                               data=b"" if remote else payload[k * width:k * width + length], is_fd=bool(flags[k] & 1),
                               bitrate_switch=bool(flags[k] & 2), error_state_indicator=bool(flags[k] & 4),
                               channel=bus))
    return out


def raw_frames(path, topics=("/frames",)) -> list[can.Message]:
    """Every frame on the raw channels whose topic ends with one of `topics`, in file order."""
    out = []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if not channel.topic.endswith(topics) or schema is None:
                continue
            bus = channel.topic.strip("/").split("/")[0]
            if schema.name == "cranehil.CanFrame":
                out.extend(_format_1(message.data, bus))
            else:
                assert schema.name == "cranehil.CanFrameBatch"
                out.extend(format_2(message.data, bus, message.log_time))
    return out


def decoded(path, topic: str) -> list[tuple[int, dict]]:
    """(log time ns, values with "source") of every `/<bus>/<Message>` decoded in the recording, in time order."""
    bus, name = topic.strip("/").split("/")
    with open(path, "rb") as f:
        return [(m.log_time, values[name]) for _, _, m in make_reader(f).iter_messages(topics=[f"/{bus}/signals"])
                if name in (values := json.loads(m.data))]


def first_difference(path_a, path_b) -> str | None:
    """None when the two files are the same bytes; otherwise where they part: the first MCAP message (topic, log
    time, payload) that differs, or the counts when one has more (a readable failure, not a megabyte diff)."""
    with open(path_a, "rb") as fa, open(path_b, "rb") as fb:
        if fa.read() == fb.read():
            return None
        fa.seek(0)
        fb.seek(0)
        a = [(c.topic, m.log_time, m.data) for _, c, m in make_reader(fa).iter_messages(log_time_order=False)]
        b = [(c.topic, m.log_time, m.data) for _, c, m in make_reader(fb).iter_messages(log_time_order=False)]
    for k, ((topic_a, time_a, data_a), (topic_b, time_b, data_b)) in enumerate(zip(a, b, strict=False)):
        if (topic_a, time_a, data_a) != (topic_b, time_b, data_b):
            at = next((i for i, (x, y) in enumerate(zip(data_a, data_b, strict=False)) if x != y),
                      min(len(data_a), len(data_b)))
            near = slice(max(0, at - 60), at + 120)
            return (f"message {k}: {topic_a} at {time_a / 1e9:.3f} s, byte {at}: {data_a[near]!r} against "
                    f"{topic_b} at {time_b / 1e9:.3f} s: {data_b[near]!r}")
    if len(a) != len(b):
        return f"the messages agree as far as the shorter file goes: {len(a)} against {len(b)}"
    return "the messages are the same: the files differ in other records (schemas, metadata, attachments)"
