"""A bus port: one python-can bus per role per process, shared by the nodes in it.

Every process opens each bus (machine, rig) once. Frames a local node sends go
to the python-can bus, for other processes and real devices, and straight into
the inboxes of the other local nodes; frames from the bus are fanned out to all
local inboxes. A CAN controller never hears its own frames, so the sender's
inbox is skipped, as python-can's `receive_own_messages=False` does. When every
node of a run is in this process (no lockstep counts to keep), the runner turns
on routing: a frame goes only to the inboxes whose node hears it (what it
subscribes to), the routes cached per identifier. A python-can `virtual` bus
that is alone on its channel (the embedded run: no other bus instance listens)
would deliver a frame to nobody, so the frame is not made a `can.Message` for
it; once another instance joins the channel, it gets every frame. Such a bus
is not polled either while nothing waits in its queue (only another instance
puts frames there).

On a real bus a frame reaches the other local nodes only once the interface
has taken it: one it refuses (a full transmit queue, ENOBUFS; a controller
that is bus-off) was never on the bus, so nobody hears it, it is counted
(`tx_errors`) and the sender told (False); an interface that fails to read
is counted (`rx_errors`). Neither is raised. Error frames from the driver
(controller state changes, bus errors) go to every local inbox.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable

import can
from can.interfaces.virtual import VirtualBus

from .frame import AnyFrame, Frame

log = logging.getLogger(__name__)

Hears = Callable[[bool, int], bool]   # hears(is_extended, arbitration_id): does the frame matter to a node
MAX_ROUTES = 4096   # identifiers remembered; a bus full of random identifiers only clears the cache more often


class BusPort:
    def __init__(self, role: str, bus: can.BusABC):
        self.role = role
        self.bus = bus
        self.inboxes: list[deque[AnyFrame]] = []
        self._hears: list[Hears | None] = []
        self._routes: dict[tuple[int, bool], tuple[deque[AnyFrame], ...]] | None = None
        self.tx_errors = 0
        self.rx_errors = 0
        self.frames_sent = 0
        # a virtual bus's channel: the queues of the bus instances on it (python-can does not echo a bus's own)
        virtual = isinstance(bus, VirtualBus) and not bus.receive_own_messages
        self._virtual_peers = bus.channel if virtual else None
        self._own_queue = bus.queue if virtual else None

    def attach(self, hears: Hears | None = None) -> deque[AnyFrame]:
        """A new inbox; with routing on it gets only the frames `hears` accepts (all of them without it)."""
        inbox: deque[AnyFrame] = deque()
        self.inboxes.append(inbox)
        self._hears.append(hears)
        if self._routes is not None:
            self._routes.clear()
        return inbox

    def set_routing(self, on: bool) -> None:
        """Deliver each frame only to the inboxes that hear it (on), or to every inbox (off: lockstep's counts)."""
        self._routes = {} if on else None

    def _targets(self, msg: AnyFrame) -> tuple[deque[AnyFrame], ...] | list[deque[AnyFrame]]:
        routes = self._routes
        if routes is None:
            return self.inboxes
        key = (msg.arbitration_id, msg.is_extended_id)
        targets = routes.get(key)
        if targets is None:
            if len(routes) >= MAX_ROUTES:
                routes.clear()
            targets = routes[key] = tuple(
                inbox for inbox, hears in zip(self.inboxes, self._hears, strict=True)
                if hears is None or hears(msg.is_extended_id, msg.arbitration_id))
        return targets

    def send(self, msg: AnyFrame, origin: deque[AnyFrame] | None = None) -> bool:
        """Send a frame; False (and counted, never raised) when the interface refused it."""
        if not self._alone():   # a virtual bus alone on its channel would give it to nobody
            try:
                self.bus.send(msg.to_message() if type(msg) is Frame else msg)
            except can.CanError as exc:
                self.tx_errors += 1
                if self.tx_errors == 1 or self.tx_errors % 1000 == 0:
                    log.warning("%s bus: send of 0x%X failed (%d so far): %s", self.role, msg.arbitration_id,
                                self.tx_errors, exc)
                return False
        for inbox in self._targets(msg):
            if inbox is not origin:
                inbox.append(msg)
        self.frames_sent += 1
        return True

    def _alone(self) -> bool:
        """A virtual bus, open, with no other instance on its channel."""
        peers = self._virtual_peers
        return peers is not None and len(peers) == 1 and peers[0] is self._own_queue

    def pump(self, timeout: float = 0.0) -> int:
        """Move frames from the bus into the inboxes; wait up to `timeout` for the first."""
        if not timeout and self._alone() and self._own_queue.empty():
            return 0
        moved = 0
        msg = self._recv(timeout)
        while msg is not None:
            for inbox in self.inboxes if msg.is_error_frame else self._targets(msg):
                inbox.append(msg)
            moved += 1
            msg = self._recv(0.0)
        return moved

    def _recv(self, timeout: float) -> can.Message | None:
        """The next frame, or None; an interface that fails to read (taken down, gone) is counted and waited out
        for `timeout`, never raised."""
        try:
            return self.bus.recv(timeout)
        except can.CanError as exc:
            self.rx_errors += 1
            if self.rx_errors == 1 or self.rx_errors % 1000 == 0:
                log.warning("%s bus: receive failed (%d so far): %s", self.role, self.rx_errors, exc)
            time.sleep(timeout)
            return None

    def close(self) -> None:
        self.bus.shutdown()
