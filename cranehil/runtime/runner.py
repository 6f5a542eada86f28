"""Running a set of nodes that share one process: lockstep (as fast as possible) or real time.

Lockstep: a clock node (`RigClock`) is the master; every node is a participant
and the master waits for all their acknowledgements each tick, so nodes in other
processes on the same buses can take part. In process: when every node is
here, the runner itself hands each node the frames of the previous tick
(counted at the start of the tick) and ticks it, the same cut as lockstep's
without the clock's frames. Real time: the nodes are ticked on a drift-free
monotonic schedule while the bus ports are pumped in between, and the garbage
is collected there too (`idle_gc`). In every mode
the objects of the start-up (modules, codecs, numba's) are frozen out of the
garbage collector's way for the run (`frozen_heap`): its collections walk only
what the run allocates, where a full one over the start-up's heap would stall
a real-time cycle for milliseconds.
"""

from __future__ import annotations

import contextlib
import gc
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from .clock import RealTimeClock
from .idle_gc import IdleCollector, collecting_when_idle
from .lockstep import LockstepMaster, LockstepParticipant
from .node import Node
from .port import BusPort
from .priority import realtime_priority


@contextlib.contextmanager
def frozen_heap() -> Iterator[None]:
    """The objects there are now frozen out of the garbage collector's way until the end (where this is the
    outermost freeze: `gc.unfreeze` thaws all)."""
    outermost = gc.get_freeze_count() == 0
    gc.freeze()
    try:
        yield
    finally:
        if outermost:
            gc.unfreeze()


@dataclass
class RunStats:
    ticks: int
    sim_time_s: float
    wall_time_s: float
    missed_cycles: int = 0
    max_lateness_s: float = 0.0
    p99_lateness_s: float = 0.0
    late_cycles: dict[str, int] = field(default_factory=dict)   # wake-ups later than 1, 5, 10 ms (late_over_1ms ...)


def pump_ports(ports: dict[str, BusPort], bus: str, timeout: float) -> None:
    """Pump every port; block up to `timeout` only on the one being waited for."""
    for name, port in ports.items():
        port.pump(timeout if name == bus else 0.0)


def serve_lockstep(node: Node, ports: dict[str, BusPort], period_s: float, tick_timeout_s: float = 10.0) -> int:
    """Run one node as a lockstep participant on its own bus connections until the master ends the run.

    This is the loop of a process (or thread) that hosts a single node; returns the ticks served.
    """
    participant = LockstepParticipant(node, period_s, tick_timeout_s)
    if not participant.acknowledges:   # in a process of its own the master could never count it
        raise ValueError(f"lockstep: no TickAck_{node.name} in the rig DBC: {node.name} cannot take part")
    node.attach(ports)
    ticks = 0
    try:
        while participant.run_tick(lambda bus, timeout: pump_ports(ports, bus, timeout)):
            ticks += 1
    finally:
        node.close()
    return ticks


class LocalRunner:
    def __init__(self, nodes: list[Node], ports: dict[str, BusPort], period_s: float, *,
                 clock_node: Node | None = None, remote_participants: tuple[str, ...] = (),
                 ack_timeout_s: float = 5.0, watch: Callable[[], None] | None = None, joined: tuple[str, ...] = ()):
        """`watch` is called whenever the runner waits for frames: a supervisor raises from it when a remote
        participant's process has died, instead of waiting out the acknowledgement time-out. `joined`: the
        remote participants that are not the rig's own (another program, a device), named so in a time-out."""
        self.nodes = nodes
        self.watch = watch
        self.ports = ports
        self.period_s = period_s
        self.clock_node = clock_node
        self.remote_participants = remote_participants
        self.ack_timeout_s = ack_timeout_s
        self.joined = joined
        for node in nodes:
            node.attach(ports)
        if clock_node is not None:  # the clock only talks on the rig bus: no machine inbox that nobody drains
            clock_node.attach({"rig": ports["rig"]})

    def pump(self, bus: str, timeout: float) -> None:
        if self.watch is not None:
            self.watch()
        pump_ports(self.ports, bus, timeout)

    def _pump_any(self, timeout: float) -> None:
        pump_ports(self.ports, next(iter(self.ports)), timeout)

    def run_lockstep(self, duration_s: float, until: Callable[[], bool] | None = None) -> RunStats:
        if self.clock_node is None:
            raise ValueError("lockstep needs a clock node (the RigClock master)")
        parts = [LockstepParticipant(n, self.period_s) for n in self.nodes]
        names = [p.node.name for p in parts if p.acknowledges] + list(self.remote_participants)
        master = LockstepMaster(self.clock_node, names, self.period_s, self.ack_timeout_s, self.joined)
        n_ticks = round(duration_s / self.period_s) + 1
        with frozen_heap():
            return self._lockstep_ticks(master, parts, n_ticks, until)

    def _lockstep_ticks(self, master: LockstepMaster, parts: list[LockstepParticipant], n_ticks: int,
                        until: Callable[[], bool] | None) -> RunStats:
        t0 = time.perf_counter()
        for _ in range(n_ticks):   # on an error (a node that died, a time-out) no stop: nobody ends as finished
            master.send_tick()
            for p in parts:
                p.run_tick(self.pump)
            master.collect(self.pump)
            if until is not None and until():
                break
        master.stop()
        for p in parts:  # hand every node the frames of the last tick, as a separate process would get them
            p.run_tick(self.pump)
        return RunStats(master.tick, (master.tick - 1) * self.period_s, time.perf_counter() - t0)

    def run_in_process(self, duration_s: float, until: Callable[[], bool] | None = None) -> RunStats:
        """Lockstep for nodes that all live in this process: each gets, at tick k, the frames of tick k-1."""
        with self._routed(), frozen_heap():
            return self._ticks_in_process(round(duration_s / self.period_s) + 1, until)

    @contextlib.contextmanager
    def _routed(self) -> Iterator[None]:
        """Without lockstep nobody counts frames: each goes only where it is heard."""
        for port in self.ports.values():
            port.set_routing(True)
        try:
            yield
        finally:
            for port in self.ports.values():
                port.set_routing(False)

    def _ticks_in_process(self, n_ticks: int, until: Callable[[], bool] | None) -> RunStats:
        t0 = time.perf_counter()
        ticks = 0
        for k in range(n_ticks):
            now = k * self.period_s
            self._pump_any(0.0)
            due = [(node, [(bus, len(inbox)) for bus, inbox in node.inboxes.items()]) for node in self.nodes]
            for node, counts in due:
                node.now = now
                for bus, count in counts:
                    if count:
                        node.drain(bus, count)
                node.tick(now)
            ticks += 1
            if until is not None and until():
                break
        self._pump_any(0.0)
        for node in self.nodes:   # the frames of the last tick, heard after it, as lockstep hands them over
            node.now = ticks * self.period_s
            for bus in node.inboxes:
                node.drain(bus)
        return RunStats(ticks, (ticks - 1) * self.period_s, time.perf_counter() - t0)

    def run_realtime(self, duration_s: float, until: Callable[[], bool] | None = None) -> RunStats:
        """Cycles on the wall clock, under SCHED_FIFO where allowed (`priority`), the garbage collected in their
        waits (`idle_gc`). What a first use would cost in the middle of a cycle is paid before: every codec's
        encoders and decoders are built, and the schedule starts once the first cycle is done (numba's kernels
        and the nodes' first calls)."""
        for codec in {id(c): c for node in self.nodes for c in node.codecs.values()}.values():
            codec.compile_all()
        with self._routed(), frozen_heap(), collecting_when_idle() as collector:
            return self._ticks_realtime(duration_s, until, collector)

    def _cycle(self, now: float) -> None:
        self._pump_any(0.0)
        for node in self.nodes:
            node.now = now
            for bus in node.inboxes:
                node.drain(bus)
            node.tick(now)

    def _ticks_realtime(self, duration_s: float, until: Callable[[], bool] | None,
                        collector: IdleCollector) -> RunStats:
        def idle(timeout_s: float) -> None:
            if not collector.collect_if(timeout_s):
                self._pump_any(timeout_s)
        t0 = time.perf_counter()
        self._cycle(0.0)
        clock = RealTimeClock(self.period_s)
        now, ticks = 0.0, 1
        with realtime_priority():
            while not (until is not None and until()):
                collector.new_cycle()
                now = clock.wait_next(idle)
                if now > duration_s + 1e-9:
                    break
                self._cycle(now)
                collector.forced()
                ticks += 1
        late = sorted(clock.lateness)
        p99 = late[min(len(late) - 1, int(0.99 * len(late)))] if late else 0.0
        return RunStats(ticks, now, time.perf_counter() - t0, clock.missed, late[-1] if late else 0.0, p99,
                        clock.late_counts())
