"""The node base class: what a node sends, what it receives, and when it steps.

A node declares its cyclic transmissions (period from the DBC cycle time), its
event transmissions, and its subscriptions, each with a staleness time-out
(default: three DBC cycle times) it can ask about. Received frames are decoded
by the bus's codec; the latest values, sender and receive time are kept per
subscription, and an optional handler runs per frame. A subscription may take
only some senders: a frame of its PGN from any other is foreign (ignored for
control, counted, never mixed into the rolling-counter check). Malformed frames, unknown
identifiers and out-of-range values are counted and logged, never raised: a
node survives any traffic. The same node runs under the lockstep and the
real-time runner; time is whatever the runner says it is, in seconds. A
node's `transceiver` stands between it and the buses: `HEALTHY` passes every
frame both ways and keeps the node running; a rig puts a faulty one there
(`rig.faults.frame_gate`), and the node's frames take the same one path
through either. Its `value_filter` sees the values of
every cyclic message before they are encoded, where a rig corrupts sensors.
A frame the interface refuses (a full transmit queue, bus-off) is counted per
bus (`tx_failed`), never raised out of the cycle; an error frame from the
driver is read (`can_errors`) into `bus_errors` and `on_bus_error`.
"""

from __future__ import annotations

import logging
import math
from collections import Counter, deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from cranehil.dbc import j1939
from cranehil.dbc.checksum import SequenceChecker
from cranehil.dbc.codec import Codec, Decoded, MessageSpec
from cranehil.dbc.errors import ProtocolError

from .can_errors import BusError, classify
from .frame import AnyFrame, Frame
from .port import BusPort

log = logging.getLogger(__name__)

Handler = Callable[[Decoded, float], None]
Producer = Callable[[float], "dict[str, float] | None"]
ValueFilter = Callable[[str, str, "dict[str, float]", float], "dict[str, float] | None"]


class Transceiver(Protocol):
    """What stands between a node and its buses (`HEALTHY`, or a rig's fault injection)."""

    def outgoing(self, bus: str, msg: AnyFrame, now: float) -> Sequence[AnyFrame]:
        """The frames that reach the bus when the node sends `msg` (none, it, changed, or more)."""

    def held(self, now: float) -> Sequence[tuple[str, AnyFrame]]:
        """Frames held back earlier that are due on their bus now."""

    def admitted(self, bus: str, frames: list[AnyFrame], now: float) -> list[AnyFrame]:
        """Of frames received from `bus`, those that reach the node."""

    def running(self, now: float) -> bool:
        """Whether the node's electronics run (False: powered off or still booting)."""

    def restart_due(self, now: float) -> bool:
        """True once when the node powers up again: it starts afresh (`Node.restart`)."""


class HealthyTransceiver:
    """A transceiver without faults: every frame passes both ways, the node always runs."""

    def outgoing(self, bus: str, msg: AnyFrame, now: float) -> tuple[AnyFrame]:
        return (msg,)

    def held(self, now: float) -> tuple[()]:
        return ()

    def admitted(self, bus: str, frames: list[AnyFrame], now: float) -> list[AnyFrame]:
        return frames

    def running(self, now: float) -> bool:
        return True

    def restart_due(self, now: float) -> bool:
        return False


HEALTHY = HealthyTransceiver()

DEFAULT_STALE_CYCLES = 3.0
FOREIGN_WINDOW_S = 1.0   # a foreign sender is reported for this long after its last frame
_EPS = 1e-9


def _next_due(due: float, period_s: float, now: float) -> float:
    """The first time after `now` on the grid `due` + k·period (k ≥ 1): late ticks skip what they missed."""
    due += period_s
    if now + _EPS >= due:
        due += period_s * (math.floor((now - due) / period_s + _EPS) + 1)
    return due


@dataclass
class Subscription:
    bus: str
    name: str
    stale_after_s: float
    handler: Handler | None = None
    check_sequence: bool = False
    sources: frozenset[int] | None = None   # the senders it takes (None: any); others are foreign
    foreign: int = 0                        # frames from any other sender: ignored, counted
    values: dict[str, float] | None = None
    source: int | None = None
    rx_time: float | None = None
    count: int = 0
    rejected: int = 0
    sequences: dict[int | None, SequenceChecker] = field(default_factory=dict)

    def age(self, now: float) -> float:
        return math.inf if self.rx_time is None else now - self.rx_time

    def is_stale(self, now: float) -> bool:
        return self.age(now) > self.stale_after_s + _EPS


_Rx = tuple[Subscription, MessageSpec, "int | None", "int | None"]


@dataclass
class Cyclic:
    bus: str
    spec: MessageSpec
    period_s: float
    producer: Producer
    source: int | None
    next_due: float = 0.0


class Node:
    """Base class of every cranehil node. Subclasses override `start` and `step`."""

    #: step period of the node's control law, seconds
    period_s: float = 0.01

    def __init__(self, name: str, codecs: dict[str, Codec], source_address: int | None = None):
        self.name = name
        self.codecs = codecs
        self.source_address = source_address
        self.ports: dict[str, BusPort] = {}
        self.inboxes: dict[str, deque[AnyFrame]] = {}
        self._subs: dict[str, dict[tuple[bool, int], Subscription]] = {bus: {} for bus in codecs}
        self._by_name: dict[tuple[str, str], Subscription] = {}
        # per identifier of a subscribed message: at most messages x 256 source addresses x destinations
        self._rx: dict[str, dict[tuple[int, bool], _Rx]] = {bus: {} for bus in codecs}
        self._cyclic: list[Cyclic] = []
        self._counters: dict[tuple[str, str], int] = {}
        self._hooks_sent = type(self).on_sent is not Node.on_sent
        self._tx: dict[tuple[str, str, int | None, int | None], tuple[MessageSpec, int]] = {}
        self.sent: dict[str, int] = dict.fromkeys(codecs, 0)   # frames sent per bus
        # of those, the bus's own frames (`Codec.is_own`): what lockstep counts
        self.sent_own: dict[str, int] = dict.fromkeys(codecs, 0)
        self.tx_failed: dict[str, int] = dict.fromkeys(codecs, 0)   # frames the interface refused, per bus
        self.last_tx_failure_s: float | None = None
        self.bus_errors: dict[str, BusError] = {}   # the last error frame's reading, per bus
        self.errors: Counter[tuple[str, str]] = Counter()
        self.now = 0.0
        self._next_step: float | None = None
        self.transceiver: Transceiver = HEALTHY
        self.value_filter: ValueFilter | None = None
        self.last_foreign_s: float | None = None   # when a frame from a sender it does not take last arrived

    # -- wiring -------------------------------------------------------------------

    def attach(self, ports: dict[str, BusPort]) -> None:
        for bus, port in ports.items():
            if bus in self.codecs:
                self.ports[bus] = port
                self.inboxes[bus] = port.attach(lambda ext, arb, bus=bus: self.hears(bus, ext, arb))

    def subscribe(self, bus: str, name: str, *, stale_after_s: float | None = None,
                  handler: Handler | None = None, check_sequence: bool = False,
                  sources: Iterable[int] | None = None) -> Subscription:
        """`sources`: the only source addresses whose frames count (J1939 matches the PGN, not the sender: a
        frame of the same PGN from another node is foreign, ignored for control, counted)."""
        spec = self.codecs[bus].message(name)
        if stale_after_s is None:
            stale_after_s = DEFAULT_STALE_CYCLES * spec.cycle_time_s if spec.cycle_time_s else math.inf
        sub = Subscription(bus, name, stale_after_s, handler, check_sequence and spec.has_counter,
                           None if sources is None else frozenset(sources))
        self._subs[bus][(spec.is_extended, spec.key)] = sub
        self._rx[bus].clear()
        self._by_name[(bus, name)] = sub
        return sub

    def subscription(self, bus: str, name: str) -> Subscription:
        return self._by_name[(bus, name)]

    def subscriptions(self) -> list[Subscription]:
        return list(self._by_name.values())

    def dbc_senders(self, bus: str, name: str) -> frozenset[int]:
        """The source addresses of the nodes the DBC has sending `name`."""
        codec = self.codecs[bus]
        senders = frozenset(codec.node_addresses[n] for n in codec.message(name).senders if n in codec.node_addresses)
        if not senders:
            raise ValueError(f"{name}: the DBC gives none of its senders an address")
        return senders

    def foreign_recently(self, now: float, window_s: float = FOREIGN_WINDOW_S) -> bool:
        """Whether a frame from a sender this node does not take arrived within the last `window_s`."""
        return self.last_foreign_s is not None and now - self.last_foreign_s <= window_s

    def every(self, bus: str, name: str, producer: Producer, *, source: int | None = None,
              period_s: float | None = None) -> None:
        """Send `name` cyclically at its DBC cycle time; `producer(now)` returns the values or None."""
        spec = self.codecs[bus].message(name)
        period = period_s or spec.cycle_time_s
        if not period:
            raise ValueError(f"{self.name}: {name} has no cycle time in the DBC; give period_s")
        self._cyclic.append(Cyclic(bus, spec, period, producer, source))

    # -- transmit -----------------------------------------------------------------

    def send(self, bus: str, name: str, values: dict[str, float], *, source: int | None = None,
             destination: int | None = None) -> bool:
        tx = self._tx.get((bus, name, source, destination))
        if tx is None:
            tx = self._transmission(bus, name, source, destination)
        spec, arb = tx
        if spec.has_counter and "Counter" not in values:
            key = (bus, name)
            counter = self._counters.get(key, -1) + 1 & 0xF
            self._counters[key] = counter
            values = {**values, "Counter": counter}
        try:
            data = spec.encoder(values)
        except ProtocolError as exc:
            self._count_error(bus, exc, name)
            return False
        return self.send_frame(bus, Frame(self.now, arb, spec.is_extended, data))

    def _transmission(self, bus: str, name: str, source: int | None,
                      destination: int | None) -> tuple[MessageSpec, int]:
        """The message and its identifier (this node's or the given source address), worked out once."""
        codec = self.codecs[bus]
        spec = codec.message(name)
        src = source if source is not None else self.source_address
        arb = codec.arbitration_id(spec, src, destination)
        tx = self._tx[(bus, name, source, destination)] = (spec, arb)
        return tx

    def send_frame(self, bus: str, msg: AnyFrame) -> bool:
        """Send a frame as it is, through the transceiver; only the frames that reach the bus are counted
        (`sent`, and `sent_own` for the bus's own, which lockstep waits for). False when the interface refused
        one."""
        is_own = self.codecs[bus].is_own
        return all([self._transmit(bus, out, is_own(out.arbitration_id, out.is_extended_id))
                    for out in self.transceiver.outgoing(bus, msg, self.now)])

    def _transmit(self, bus: str, msg: AnyFrame, own: bool) -> bool:
        if not self.ports[bus].send(msg, self.inboxes[bus]):   # refused: never on the bus, counted
            self.tx_failed[bus] += 1
            self.last_tx_failure_s = self.now
            return False
        self.sent[bus] += 1
        if own:
            self.sent_own[bus] += 1
        if self._hooks_sent:
            self.on_sent(bus, msg)
        return True

    def tx_failed_recently(self, now: float, window_s: float = FOREIGN_WINDOW_S) -> bool:
        """Whether the interface refused one of this node's frames within the last `window_s`."""
        return self.last_tx_failure_s is not None and now - self.last_tx_failure_s <= window_s

    def on_sent(self, bus: str, msg: AnyFrame) -> None:
        """Called with every frame this node sends (the recorder logs its own)."""

    # -- receive ------------------------------------------------------------------

    def hears(self, bus: str, is_extended: bool, arbitration_id: int) -> bool:
        """Whether a frame can matter to this node (ports route by it in process): a subscribed message."""
        key = j1939.pgn_of(arbitration_id) if is_extended else arbitration_id
        return (is_extended, key) in self._subs[bus]

    def handle_frame(self, bus: str, msg: AnyFrame) -> None:
        """Decode one received frame into its subscription; count anything wrong with it."""
        if msg.is_error_frame or msg.is_remote_frame:
            if msg.is_error_frame:
                error = self.bus_errors[bus] = classify(msg.arbitration_id, bytes(msg.data))
                self.on_bus_error(bus, error)
            return
        rx = self._rx[bus].get((msg.arbitration_id, msg.is_extended_id))
        if rx is None:
            rx = self._receiving(bus, msg.arbitration_id, msg.is_extended_id)
            if rx is None:
                return
        sub, spec, source, destination = rx
        if sub.sources is not None and source not in sub.sources:
            sub.foreign += 1
            self.last_foreign_s = self.now
            if sub.foreign == 1 or sub.foreign % 1000 == 0:
                log.warning("%s: %s from 0x%02X ignored: it takes %s only from %s (%d so far)", self.name, sub.name,
                            source if source is not None else -1, sub.name,
                            ", ".join(f"0x{a:02X}" for a in sorted(sub.sources)), sub.foreign)
            return
        try:
            values = spec.decoder(msg.data)
            if sub.check_sequence:
                checker = sub.sequences.get(source)
                if checker is None:
                    checker = sub.sequences[source] = SequenceChecker(sub.name)
                checker.check(int(values["Counter"]))
        except ProtocolError as exc:
            sub.rejected += 1
            self._count_error(bus, exc, sub.name)
            self.on_rejected(sub, exc, msg)
            return
        sub.values = values
        sub.source = source
        sub.rx_time = self.now
        sub.count += 1
        if sub.handler is not None:
            sub.handler(Decoded(spec.name, values, source, destination), self.now)

    def _receiving(self, bus: str, arbitration_id: int, is_extended: bool) -> _Rx | None:
        """The subscription and message of a subscribed identifier (remembered), None for any other."""
        key = j1939.pgn_of(arbitration_id) if is_extended else arbitration_id
        sub = self._subs[bus].get((is_extended, key))
        if sub is None:
            return None
        spec, source, destination = self.codecs[bus].route(arbitration_id, is_extended)
        rx = self._rx[bus][(arbitration_id, is_extended)] = (sub, spec, source, destination)
        return rx

    def drain(self, bus: str, limit: int | None = None) -> int:
        """Handle up to `limit` frames waiting in the inbox (all of them when None)."""
        frames = self._from_inbox(bus, limit)
        handle = self.handle_frame
        for msg in frames:
            handle(bus, msg)
        return len(frames)

    def _from_inbox(self, bus: str, limit: int | None = None) -> list[AnyFrame]:
        """Up to `limit` frames taken from the inbox (all when None), those the transceiver lets through (a node
        that powers up now restarts first)."""
        inbox = self.inboxes.get(bus)
        if not inbox:
            return []
        self._power_up_if_due()
        n = len(inbox) if limit is None else min(limit, len(inbox))
        return self.transceiver.admitted(bus, [inbox.popleft() for _ in range(n)], self.now)

    def receive(self, bus: str, msg: AnyFrame) -> None:
        """Handle one frame taken from the bus outside the inbox (lockstep's participant, a replay), through the
        transceiver as `drain` takes them."""
        self._power_up_if_due()
        for frame in self.transceiver.admitted(bus, [msg], self.now):
            self.handle_frame(bus, frame)

    def on_bus_error(self, bus: str, error: BusError) -> None:
        """Called with what each error frame of `bus` says (its controller's state, what went wrong)."""
        if error.state in ("error-passive", "bus-off"):
            log.warning("%s: %s bus %s", self.name, bus, error.describe())

    def on_rejected(self, sub: Subscription, exc: ProtocolError, msg: AnyFrame) -> None:
        """Called for a frame of a subscribed message that failed decoding or the counter check."""

    def _count_error(self, bus: str, exc: ProtocolError, name: str) -> None:
        key = (type(exc).__name__, name)
        self.errors[key] += 1
        n = self.errors[key]
        if n == 1 or n % 1000 == 0:
            log.warning("%s: %s frame rejected (%d so far): %s", self.name, bus, n, exc)

    # -- time ---------------------------------------------------------------------

    def start(self, now: float) -> None:
        """Called once before the first tick (address claim, initial state)."""

    def step(self, now: float) -> None:
        """The node's control law, every `period_s`."""

    def restart(self) -> None:
        """Power up afresh: `start` runs again at the next tick, the transmit counters from zero (a node with
        more volatile state resets it too)."""
        self._next_step = None
        self._counters.clear()

    def _power_up_if_due(self) -> None:
        if self.transceiver.restart_due(self.now):
            self.restart()

    def _transceiver_tick(self, now: float) -> bool:
        """Power up if due, send the held-back frames now due; False while the node is not running (its
        electronics off)."""
        self._power_up_if_due()
        for bus, msg in self.transceiver.held(now):
            self._transmit(bus, msg, self.codecs[bus].is_own(msg.arbitration_id, msg.is_extended_id))
        return self.transceiver.running(now)

    def tick(self, now: float) -> None:
        """Run everything due at `now`: the step, then the cyclic transmissions."""
        self.now = now
        if not self._transceiver_tick(now):
            return
        if self._next_step is None:
            self._next_step = now
            for c in self._cyclic:
                c.next_due = now
            self.start(now)
        reached = now + _EPS
        if reached >= self._next_step:
            self.step(now)
            self._next_step = _next_due(self._next_step, self.period_s, now)
        for c in self._cyclic:
            if reached >= c.next_due:
                values = c.producer(now)
                if values is not None and self.value_filter is not None:
                    values = self.value_filter(c.bus, c.spec.name, values, now)
                if values is not None:
                    self.send(c.bus, c.spec.name, values, source=c.source)
                c.next_due = _next_due(c.next_due, c.period_s, now)

    def close(self) -> None:
        """Release what the node holds (files, hardware); called once at the end of a run."""
