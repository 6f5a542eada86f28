"""The raw-frame channel format (recording format 2): a batch of frames per MCAP message, in binary columns.

One message on `/<bus>/frames` (or `/<bus>/foreign`) holds the frames of one
tick of one bus (the recorder's) or of up to 10 ms of one channel (the
python-can plugin's). The layout is published in the schema record
(`SCHEMA_TEXT`, below). Columns rather than records: each column is alike
from frame to frame (identifiers, lengths, time offsets that are zero in a
simulated run), so zstd packs them to a few bytes a frame, less than BLF;
they are read back into numpy columns by a compiled scan (`frame_columns`)
without a Python object per frame. Recording format 1 (one JSON message per
frame) is only read to upgrade it (`tools.upgrade`); the file's
`cranehil.recording` metadata names the format.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

SCHEMA_NAME = "cranehil.CanFrameBatch"
SCHEMA_ENCODING = "cranehil.columns"
MESSAGE_ENCODING = "cranehil.can-frame-batch"
SCHEMA_TEXT = b"""cranehil CAN frame batch, recording format 2. Little-endian; n frames, data width W.
header   u8 layout version (2), u8 W (8: no frame has more data bytes, else 64), u16 reserved (0), u32 n
columns  i64[n] the frame's log time minus the message's log time, ns (0 for a tick's frames)
         i64[n] the frame's bus timestamp minus its log time, ns (0 in a simulated run)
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

ID_MASK = 0x1FFFFFFF
MAX_DATA = 64

#: one frame to encode: (log time ns, bus timestamp ns, `can_id(...)`, data length, data, FD flags)
Frame = tuple[int, int, int, int, bytes, int]


def can_id(arbitration_id: int, extended: bool, remote: bool, error: bool) -> int:
    """The identifier (its 29 bits) with SocketCAN's flags."""
    return (arbitration_id & ID_MASK) | (EFF_FLAG if extended else 0) | (RTR_FLAG if remote else 0) | (
        ERR_FLAG if error else 0)


def fd_flags(is_fd: bool, bitrate_switch: bool, error_state_indicator: bool) -> int:
    return (FD if is_fd else 0) | (BRS if bitrate_switch else 0) | (ESI if error_state_indicator else 0)


def encode_batch(log_time_ns: int, frames: Sequence[Frame]) -> bytes:
    """The frames as one message logged at `log_time_ns` (at most the first of theirs); data past CAN FD's 64
    bytes, or past a frame's length, is not kept."""
    n = len(frames)
    logged, stamps, idents, lengths, data, flags = zip(*frames, strict=True)
    lengths = [min(length, MAX_DATA) for length in lengths]
    width = 8 if max(lengths) <= 8 and all(len(d) <= 8 for d in data) else MAX_DATA
    return b"".join((HEADER.pack(FORMAT_VERSION, width, 0, n),
                     struct.pack(f"<{n}q", *(t - log_time_ns for t in logged)),
                     struct.pack(f"<{n}q", *(b - t for b, t in zip(stamps, logged, strict=True))),
                     struct.pack(f"<{n}I", *idents), bytes(lengths), bytes(flags),
                     b"".join(d[:length].ljust(width, b"\0") for d, length in zip(data, lengths, strict=True))))
