"""A bus port: one python-can bus per role per process, shared by the nodes in it.

Every process opens each bus (machine, rig) once. Frames a local node sends go
to the python-can bus, for other processes and real devices, and straight into
the inboxes of the other local nodes; frames from the bus are fanned out to all
local inboxes. A CAN controller never hears its own frames, so the sender's
inbox is skipped, as python-can's `receive_own_messages=False` does.
"""

from __future__ import annotations

import logging
from collections import deque

import can

log = logging.getLogger(__name__)


class BusPort:
    def __init__(self, role: str, bus: can.BusABC):
        self.role = role
        self.bus = bus
        self.inboxes: list[deque[can.Message]] = []
        self.tx_errors = 0
        self.frames_sent = 0

    def attach(self) -> deque[can.Message]:
        inbox: deque[can.Message] = deque()
        self.inboxes.append(inbox)
        return inbox

    def send(self, msg: can.Message, origin: deque[can.Message] | None = None) -> bool:
        """Send a frame; False (and counted) when the interface refused it."""
        for inbox in self.inboxes:
            if inbox is not origin:
                inbox.append(msg)
        try:
            self.bus.send(msg)
        except can.CanError as exc:
            self.tx_errors += 1
            log.warning("%s bus: send of 0x%X failed: %s", self.role, msg.arbitration_id, exc)
            return False
        self.frames_sent += 1
        return True

    def pump(self, timeout: float = 0.0) -> int:
        """Move frames from the bus into the inboxes; wait up to `timeout` for the first."""
        moved = 0
        msg = self.bus.recv(timeout)
        while msg is not None:
            if not msg.is_error_frame:
                for inbox in self.inboxes:
                    inbox.append(msg)
                moved += 1
            msg = self.bus.recv(0.0)
        return moved

    def close(self) -> None:
        self.bus.shutdown()
