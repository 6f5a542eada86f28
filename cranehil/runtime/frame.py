"""A frame as the nodes of one process hand it to each other: a `can.Message` only once it goes to python-can.

A node's frame goes straight into the inboxes of the other nodes in its
process, and to the python-can bus for everyone else (`BusPort.send`). Inside
the process a `can.Message` is not needed, and building one (its checks, its
bytearray) took about as long as encoding the frame. So a node sends a
`Frame`, which carries what the nodes, the recorder and the transceivers read
of a received `can.Message` (identifier, format, data bytes, time in s), and
becomes a `can.Message` where it goes to python-can. The payload is the
codec's bytes either way: the DBC contract is the same.
"""

from __future__ import annotations

import can


class Frame:
    """A data frame a node sent: read like a received `can.Message` (never an error or remote frame)."""

    __slots__ = ("arbitration_id", "data", "is_extended_id", "timestamp")
    is_error_frame = False
    is_remote_frame = False
    is_fd = False

    def __init__(self, timestamp: float, arbitration_id: int, is_extended_id: bool, data: bytes):
        self.timestamp = timestamp
        self.arbitration_id = arbitration_id
        self.is_extended_id = is_extended_id
        self.data = data

    @property
    def dlc(self) -> int:
        return len(self.data)

    def to_message(self) -> can.Message:
        """The same frame as python-can sends it."""
        return can.Message(timestamp=self.timestamp, arbitration_id=self.arbitration_id,
                           is_extended_id=self.is_extended_id, data=self.data)

    def __repr__(self) -> str:
        return (f"Frame({self.timestamp!r}, 0x{self.arbitration_id:X}, {self.is_extended_id}, "
                f"{bytes(self.data).hex(' ')})")


AnyFrame = Frame | can.Message   # what an inbox holds: the process's own frames, and python-can's received ones
