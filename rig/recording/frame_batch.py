"""The raw-frame channel format (recording format 2): a batch of frames per MCAP message, fixed binary records.

One message on `/<bus>/frames` (or `/<bus>/foreign`) holds the frames of one
tick of one bus, all logged at the message's log time. Layout, little-endian,
published in the schema record (`SCHEMA_TEXT`):

    header  u8 layout version (2), u8 data width W (8 or 64), u16 reserved (0)
    record  f8 bus timestamp s, u32 CAN identifier with SocketCAN's flags
            (0x80000000 extended, 0x40000000 remote, 0x20000000 error frame),
            u8 data length (bytes), u8 FD flags (1 FD, 2 bit-rate switch,
            4 error state indicator), u16 reserved (0), W data bytes (zero past
            the length); repeated to the end of the message

A batch of classic frames has W = 8 (24 B a record), one with any CAN FD
frame longer than 8 bytes W = 64. Fixed records are read back into numpy
columns by a compiled scan (`frame_columns`) without a Python object per
frame, and compress to a few bytes a frame. Recording format 1 (one JSON message per frame)
is still read (`raw_channels`); the file's `cranehil.recording` metadata names the format.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable

SCHEMA_NAME = "cranehil.CanFrameBatch"
SCHEMA_ENCODING = "cranehil.struct"
MESSAGE_ENCODING = "cranehil.can-frame-batch"
FORMAT_VERSION = 2
FORMAT_METADATA = "cranehil.recording"   # metadata record: {"format": "2"}
FRAMES_METADATA = "cranehil.frames"      # metadata record written at the end: {raw topic: frames}
EFF_FLAG, RTR_FLAG, ERR_FLAG = 0x80000000, 0x40000000, 0x20000000
ID_MASK = 0x1FFFFFFF
FD, BRS, ESI = 1, 2, 4
HEADER = struct.Struct("<BBH")
SCHEMA_TEXT = b"""cranehil CAN frame batch, recording format 2: one message = one tick of one bus, little-endian.
header  u8 layout version (2), u8 data width W (8 or 64), u16 reserved (0)
record  f8 bus timestamp s, u32 CAN identifier with SocketCAN's flags
        (0x80000000 extended, 0x40000000 remote, 0x20000000 error frame),
        u8 data length (bytes), u8 FD flags (1 FD, 2 bit-rate switch,
        4 error state indicator), u16 reserved (0), W data bytes (zero past
        the length); repeated to the end of the message
"""


_RECORD = {width: struct.Struct(f"<dIBBH{width}s") for width in (8, 64)}


def can_id(arbitration_id: int, extended: bool, remote: bool, error: bool) -> int:
    return arbitration_id | (EFF_FLAG if extended else 0) | (RTR_FLAG if remote else 0) | (ERR_FLAG if error else 0)


def encode_batch(frames: Iterable[tuple[float, int, int, bytes, int]]) -> bytes:
    """(bus timestamp s, `can_id(...)`, data length, data, FD flags) per frame, to one message; a remote frame
    has its DLC as length and no data."""
    frames = list(frames)
    width = 8 if all(f[2] <= 8 for f in frames) else 64
    pack = _RECORD[width].pack
    return HEADER.pack(FORMAT_VERSION, width, 0) + b"".join(
        pack(t, ident, length, fd, 0, data) for t, ident, length, data, fd in frames)
