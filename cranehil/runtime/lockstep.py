"""Lockstep simulated time over the rig bus: the master's ticks and the participants' acks.

The master sends `Tick(k, MachineFrames)`; simulated time is k times the tick
period. Each participant then takes the rig frames that precede the tick and
exactly the machine-bus frames the others sent in tick k-1 (the count in the
tick, less its own; machine and rig frames travel on different buses, so order
between them is not given and the count is what makes the cut exact), runs its
node for time t_k, and acknowledges with the number of machine frames it sent.
The master waits for every acknowledgement; after the time-out it raises
`LockstepTimeout`, naming the silent participants. Frames sent in tick k are
seen by the others in tick k+1 (the last tick's, at the stop, at the time
tick k+1 would have had), in one process or across many, so a run with
the same seed produces the same frames in every layout. Frames on a shared
machine bus that are not the rig's (another ECU, a tester: not a DBC message
from a DBC node, `Codec.is_own`) are handed to the nodes as they come but not
counted, so they never move the cut.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from cranehil.dbc.codec import Codec

from .frame import AnyFrame
from .node import Node

STOP_TICK = 0xFFFFFFFF

Wait = Callable[[str, float], object]  # wait(bus, timeout_s): pump that bus, blocking up to timeout_s


class LockstepTimeout(RuntimeError):
    def __init__(self, what: str, missing: Iterable[str], timeout_s: float, outside: Iterable[str] = ()):
        """`outside`: the nodes joined from outside the rig (another program, a device), said as such."""
        self.missing = sorted(missing)
        joined = [n for n in self.missing if n in set(outside)]
        hint = (f" ({', '.join(joined)}: joined from outside the rig, must answer every Tick with "
                f"{', '.join(f'TickAck_{n}' for n in joined)}; dbc/INTERFACE.md, Lockstep)" if joined else "")
        super().__init__(f"lockstep: no {what} from {', '.join(self.missing)} within {timeout_s:g} s{hint}")


def _no_wait(_bus: str, _timeout: float) -> None:
    return None


class LockstepMaster:
    """Sends the ticks and collects the acknowledgements (runs inside a node's ports)."""

    def __init__(self, node: Node, participants: Iterable[str], period_s: float, ack_timeout_s: float = 5.0,
                 outside: Iterable[str] = ()):
        self.node = node
        self.outside = tuple(outside)   # participants joined from outside the rig (named so in a time-out)
        self.rig: Codec = node.codecs["rig"]
        self.participants = list(participants)
        self.period_s = period_s
        self.ack_timeout_s = ack_timeout_s
        self.tick = 0
        self.machine_frames = 0
        self._ack_ids = {self.rig.message(f"TickAck_{p}").frame_id: p for p in self.participants}
        self._acks: dict[int, dict[str, int]] = {}

    def time_of(self, tick: int) -> float:
        return tick * self.period_s

    def send_tick(self) -> float:
        self.node.now = self.time_of(self.tick)
        self.node.send("rig", "Tick", {"TickNumber": self.tick, "MachineFrames": self.machine_frames})
        return self.node.now

    def collect(self, wait: Wait = _no_wait) -> None:
        """Wait for every participant's ack of the current tick, then advance."""
        deadline = time.monotonic() + self.ack_timeout_s
        acks = self._acks.setdefault(self.tick, {})
        inbox = self.node.inboxes["rig"]
        while True:
            while inbox:
                self._take(inbox.popleft())
            if len(acks) == len(self.participants):
                break
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise LockstepTimeout(f"acknowledgement of tick {self.tick}",
                                      set(self.participants) - set(acks), self.ack_timeout_s, self.outside)
            wait("rig", min(remaining, 0.05))
        self.machine_frames = sum(self._acks.pop(self.tick).values())
        self.tick += 1

    def _take(self, msg: AnyFrame) -> None:
        who = self._ack_ids.get(msg.arbitration_id)
        if who is None or msg.is_extended_id:
            return
        values = self.rig.decode(msg.arbitration_id, bytes(msg.data), False).values
        self._acks.setdefault(int(values["TickNumber"]), {})[who] = int(values["MachineFrames"])

    def stop(self) -> None:
        self.node.send("rig", "Tick", {"TickNumber": STOP_TICK, "MachineFrames": self.machine_frames})


class LockstepParticipant:
    """Runs one node one tick at a time under the master's ticks."""

    def __init__(self, node: Node, period_s: float, tick_timeout_s: float = 10.0):
        """A node without a `TickAck_<name>` in the rig DBC (the observer) takes part without acknowledging, in
        the master's process only (`acknowledges`), and may send no machine-bus frame: none would be counted."""
        self.node = node
        self.period_s = period_s
        self.tick_timeout_s = tick_timeout_s
        self.rig: Codec = node.codecs["rig"]
        self._tick_id = self.rig.message("Tick").frame_id
        self._ack = f"TickAck_{node.name}"
        self.acknowledges = self._ack in self.rig.messages
        self._sent_machine_last = 0
        self.tick: int | None = None

    def _next_tick(self, wait: Wait) -> tuple[int, int]:
        """Wait for the next tick; hand the rig frames before it to the node, stamped with the tick's time."""
        inbox = self.node.inboxes["rig"]
        deadline = time.monotonic() + self.tick_timeout_s
        before: list[AnyFrame] = []
        while True:
            while inbox:
                msg = inbox.popleft()
                before.append(msg)
                if msg.arbitration_id == self._tick_id and not msg.is_extended_id:
                    v = self.rig.decode(msg.arbitration_id, bytes(msg.data), False).values
                    tick = int(v["TickNumber"])
                    if tick != STOP_TICK:
                        self.node.now = tick * self.period_s
                    elif self.tick is not None:   # the last tick's frames are heard after it, as every frame is
                        self.node.now = (self.tick + 1) * self.period_s   # heard the tick after it was sent
                    for frame in before:
                        self.node.receive("rig", frame)
                    return tick, int(v["MachineFrames"])
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise LockstepTimeout("tick", ["RigClock"], self.tick_timeout_s)
            wait("rig", min(remaining, 0.05))

    def _take_machine(self, count: int, wait: Wait) -> None:
        """Hand the node the `count` machine-bus frames the rig sent last tick, and the foreign frames (other
        ECUs on a shared bus) that came with them: those are not the rig's, so they are not counted."""
        inbox = self.node.inboxes.get("machine")
        if inbox is None:
            return
        own = self.node.codecs["machine"].is_own
        deadline = time.monotonic() + self.tick_timeout_s
        while count > 0:
            while inbox and count > 0:
                msg = inbox.popleft()
                count -= own(msg.arbitration_id, msg.is_extended_id)
                self.node.receive("machine", msg)
            if count <= 0:
                break
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise LockstepTimeout(f"{count} machine-bus frames of tick {self.tick}", ["the bus"],
                                      self.tick_timeout_s)
            wait("machine", min(remaining, 0.05))

    def run_tick(self, wait: Wait = _no_wait) -> bool:
        """Handle the next tick; False when the master ended the run."""
        before = self.node.sent_own.get("machine", 0)  # handlers may answer frames while they are taken in
        tick, machine_frames = self._next_tick(wait)
        self._take_machine(machine_frames - self._sent_machine_last, wait)
        if tick == STOP_TICK:
            return False  # the last tick's frames are handled; the node closes next
        self.tick = tick
        self.node.tick(tick * self.period_s)
        sent = self.node.sent_own.get("machine", 0) - before   # counted as the others count them: the bus's own
        self._sent_machine_last = sent
        if self.acknowledges:
            self.node.send("rig", self._ack, {"TickNumber": tick, "MachineFrames": sent})
        elif sent:
            raise RuntimeError(f"lockstep: {self.node.name} sent {sent} machine-bus frames and has no TickAck_"
                               f"{self.node.name} in the rig DBC to count them")
        return True
