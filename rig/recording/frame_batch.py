"""The raw-frame channel format (recording format 2): a batch of frames per MCAP message, in binary columns.

One message on `/<bus>/frames` (or `/<bus>/foreign`) holds the frames of one
tick of one bus (the recorder's) or of up to 10 ms of one channel (the
python-can plugin's). The layout is published in the schema record
(`SCHEMA_TEXT`, below). Columns rather than records: each column is alike
from frame to frame (identifiers, lengths, time offsets that are zero in a
simulated run), so zstd packs them to a few bytes a frame, less than BLF;
they are read back into numpy columns by a compiled scan (`frame_columns`)
without a Python object per frame. Recording format 1 (one JSON message per
frame) is still read (`raw_channels`); the file's `cranehil.recording`
metadata names the format.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

SCHEMA_NAME = "cranehil.CanFrameBatch"
SCHEMA_ENCODING = "cranehil.columns"
MESSAGE_ENCODING = "cranehil.can-frame-batch"
SCHEMA_TEXT = b"""cranehil CAN frame batch, recording format 2. Little-endian; n frames, data width W.
header   u8 layout version (2), u8 W (8: classic frames only, 64: CAN FD), u16 reserved (0), u32 n
columns  i64[n] bus timestamp minus the message's log time, ns
         u32[n] CAN identifier with SocketCAN's flags: 0x80000000 extended, 0x40000000 remote,
                0x20000000 error frame
         u8[n]  data length, bytes (a remote frame's: its DLC, with no data)
         u8[n]  FD flags: 1 FD frame, 2 bit-rate switch, 4 error state indicator
         u8[n*W] data, W bytes a frame, zero past its length
"""
FORMAT_VERSION = 2
FORMAT_METADATA = "cranehil.recording"   # metadata record: {"format": "2"}
FRAMES_METADATA = "cranehil.frames"      # metadata record written at the end: {raw topic: frames}
EFF_FLAG, RTR_FLAG, ERR_FLAG = 0x80000000, 0x40000000, 0x20000000
FD, BRS, ESI = 1, 2, 4
HEADER = struct.Struct("<BBHI")

#: one frame to encode: (bus timestamp ns, `can_id(...)`, data length, data, FD flags)
Frame = tuple[int, int, int, bytes, int]


def can_id(arbitration_id: int, extended: bool, remote: bool, error: bool) -> int:
    return arbitration_id | (EFF_FLAG if extended else 0) | (RTR_FLAG if remote else 0) | (ERR_FLAG if error else 0)


def encode_batch(log_time_ns: int, frames: Sequence[Frame]) -> bytes:
    """The frames as one message logged at `log_time_ns`."""
    n = len(frames)
    width = 8 if all(f[2] <= 8 for f in frames) else 64
    offsets, idents, lengths, data, flags = zip(*frames, strict=True)
    return b"".join((HEADER.pack(FORMAT_VERSION, width, 0, n),
                     struct.pack(f"<{n}q", *(t - log_time_ns for t in offsets)),
                     struct.pack(f"<{n}I", *idents), bytes(lengths), bytes(flags),
                     b"".join(d.ljust(width, b"\0") for d in data)))
