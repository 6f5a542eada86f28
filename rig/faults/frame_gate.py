"""A node's transceiver under the scenario's faults: what it sends and hears on the machine bus, and when it runs.

Frame faults act on the frames of one DBC message, or on every frame a node
sends (by its source address), as the sending node's transceiver would lose,
hold back, repeat or garble them: `frame_drop` and `frame_duplicate` (with a
probability), `frame_delay` (held `delay_ms`, then sent in order),
`frame_corrupt` (`bits` random bits flipped, which breaks the checksum, or
the frame cut or padded to a wrong `dlc`). `bus_off`: the node's controller
has left the machine bus (its application runs on) and returns when the
fault ends. `valve_silent`: the valve is dead (no power: nothing sent or
heard on either bus, its spool centred by its spring) and boots when the
fault ends; `valve_reset`: it restarts at `at_s`, silent for `boot_s`, and
comes back with an address claim and its committed parameters.
`operator_silent`: the operator's unit sends nothing. The lockstep clock's
frames always pass: they are the simulation's, not the device's. All
randomness comes from the run's seed.
"""

from __future__ import annotations

import math

import can
import numpy as np

from cranehil.dbc.codec import Codec
from cranehil.dbc.errors import ProtocolError
from cranehil.runtime.frame import AnyFrame

from .spec import EPS, Fault

FRAME_KINDS = ("frame_drop", "frame_delay", "frame_duplicate", "frame_corrupt")
GATE_KINDS = (*FRAME_KINDS, "bus_off", "valve_silent", "valve_reset", "operator_silent")
SEED_STREAM = 0xFA17


def clock_ids(rig: Codec) -> frozenset[int]:
    """The lockstep clock's identifiers on the rig bus (Tick, TickAck_*)."""
    return frozenset(spec.frame_id for spec in rig.messages.values()
                     if spec.name == "Tick" or spec.name.startswith("TickAck_"))


def applies(fault: Fault, node: str, valves: dict[str, str]) -> bool:
    """Whether `fault` lives in the transceiver of the node named `node`; `valves` names each joint's valve."""
    if fault.kind in FRAME_KINDS:
        return True   # a message's frames (whoever sends them) or a node's: told apart per frame
    if fault.kind == "bus_off":
        return fault.target == node
    if fault.kind in ("valve_silent", "valve_reset"):
        return valves[fault.target] == node
    return fault.kind == "operator_silent" and node == "Operator"


class FrameGate:
    def __init__(self, faults: list[Fault], codecs: dict[str, Codec], seed: int, addresses: dict[str, int]):
        """`faults` are those that `applies` gave this node; `addresses` the machine DBC's node addresses."""
        self.frame_faults = [f for f in faults if f.kind in FRAME_KINDS]
        self.deaf_machine = [f for f in faults if f.kind in ("bus_off", "operator_silent")]
        self.off = [f for f in faults if f.kind in ("valve_silent", "valve_reset")]
        self._machine = codecs["machine"]
        self._clock = clock_ids(codecs["rig"])
        self._addresses = addresses
        self._names: dict[tuple[int, bool], str | None] = {}
        self._rng = np.random.default_rng([seed, SEED_STREAM])
        self._held: list[tuple[float, str, AnyFrame]] = []
        self._restarted: set[int] = set()   # the faults whose end has restarted the node

    # -- the Transceiver protocol --------------------------------------------------------------------------------

    def outgoing(self, bus: str, msg: AnyFrame, now: float) -> list[AnyFrame]:
        if self._is_clock(bus, msg):
            return [msg]
        if self._powered_off(now) or (bus == "machine" and self._off_machine_bus(now)):
            return []
        if bus != "machine":
            return [msg]
        out = [msg]
        for fault in self.frame_faults:
            if fault.active(now) and self._matches(fault, msg):
                out = [m for frame in out for m in self._apply(fault, frame, now, bus)]
        return out

    def held(self, now: float) -> list[tuple[str, AnyFrame]]:
        """The held-back frames now due; those due while the node is off or off the bus are lost with it."""
        due = [(bus, msg) for t, bus, msg in self._held if t <= now + EPS]
        if not due:
            return []
        self._held = [h for h in self._held if h[0] > now + EPS]
        if self._powered_off(now):
            return []
        return [(bus, msg) for bus, msg in due if bus != "machine" or not self._off_machine_bus(now)]

    def admitted(self, bus: str, frames: list[AnyFrame], now: float) -> list[AnyFrame]:
        """What a node powered off or off the machine bus (bus-off) hears: the lockstep clock's frames only."""
        deaf = self._powered_off(now) or (
            bus == "machine" and any(f.active(now) and f.kind == "bus_off" for f in self.deaf_machine))
        return [msg for msg in frames if self._is_clock(bus, msg)] if deaf else frames

    def running(self, now: float) -> bool:
        return not self._powered_off(now)

    def restart_due(self, now: float) -> bool:
        for fault in self.off:
            if fault.end_s <= now + EPS and fault.index not in self._restarted and math.isfinite(fault.end_s):
                self._restarted.add(fault.index)
                return True
        return False

    # -- the faults ------------------------------------------------------------------------------------------------

    def _is_clock(self, bus: str, msg: AnyFrame) -> bool:
        """A lockstep clock frame (the simulation's, not the device's: always through)."""
        return bus == "rig" and not msg.is_extended_id and msg.arbitration_id in self._clock

    def _powered_off(self, now: float) -> bool:
        return any(f.active(now) for f in self.off)

    def _off_machine_bus(self, now: float) -> bool:
        return any(f.active(now) for f in self.deaf_machine)

    def _matches(self, fault: Fault, msg: AnyFrame) -> bool:
        address = self._addresses.get(fault.target)
        if address is not None:
            return msg.is_extended_id and (msg.arbitration_id & 0xFF) == address
        key = (msg.arbitration_id, msg.is_extended_id)
        if key not in self._names:
            try:
                self._names[key] = self._machine.lookup(*key).name
            except ProtocolError:
                self._names[key] = None
        return self._names[key] == fault.target

    def _apply(self, fault: Fault, msg: AnyFrame, now: float, bus: str) -> list[AnyFrame]:
        p = fault.params
        if fault.kind == "frame_drop":
            return [] if self._rng.random() < p["probability"] else [msg]
        if fault.kind == "frame_duplicate":
            return [msg, _copy(msg, bytes(msg.data))] if self._rng.random() < p["probability"] else [msg]
        if fault.kind == "frame_delay":
            self._held.append((now + p["delay_ms"] / 1000.0, bus, msg))
            return []
        if fault.kind != "frame_corrupt":
            raise ValueError(f"{fault.kind} is no frame fault")
        if self._rng.random() >= p["probability"]:
            return [msg]
        return [self._corrupt(msg, int(p["bits"]), int(p["dlc"]))]

    def _corrupt(self, msg: AnyFrame, bits: int, dlc: int) -> can.Message:
        data = bytearray(msg.data)
        if dlc >= 0:
            return _copy(msg, bytes((data + bytes(8))[:dlc]))
        for bit in self._rng.choice(len(data) * 8, size=min(bits, len(data) * 8), replace=False):
            data[bit // 8] ^= 1 << (bit % 8)
        return _copy(msg, bytes(data))


def _copy(msg: AnyFrame, data: bytes) -> can.Message:
    return can.Message(timestamp=msg.timestamp, arbitration_id=msg.arbitration_id, is_extended_id=msg.is_extended_id,
                       data=data, dlc=len(data))
