"""Fast, strict frame codec over a cantools database.

cantools parses the DBC (once per content: `parse_cache`); `compiled` turns each message into a generated
encoder and decoder, a few integer operations per signal. J1939 frames are matched by PGN, ignoring priority, source
and (for PDU1) destination address, which cantools cannot do (cantools issue
#736); the sender's address comes back with the decoded values and is filled in
on encode. Checksums are computed and verified here; unused bits are sent as 1
(J1939 "not available"). Every failure is a typed `ProtocolError` naming the
message and signal. Enumerated signals decode to their integer value; the value
tables are on `SignalSpec.choices`.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import can
import cantools

from . import MACHINE_DBC, RIG_DBC, j1939
from .compiled import build_decoder, build_encoder
from .errors import UnknownFrameError, UnknownMessageError
from .parse_cache import load_database

MAX_OWN_IDS = 4096


@dataclass(frozen=True, slots=True)
class SignalSpec:
    name: str
    start: int
    length: int
    signed: bool
    is_float: bool
    scale: float
    offset: float
    minimum: float
    maximum: float
    unit: str
    comment: str
    choices: dict[int, str]
    mux_ids: frozenset[int] | None
    is_multiplexer: bool

    @property
    def mask(self) -> int:
        return (1 << self.length) - 1

    @property
    def raw_min(self) -> int:
        return -(1 << (self.length - 1)) if self.signed else 0

    @property
    def raw_max(self) -> int:
        return (1 << (self.length - 1)) - 1 if self.signed else (1 << self.length) - 1


@dataclass(slots=True)
class MessageSpec:
    name: str
    key: int
    frame_id: int
    is_extended: bool
    length: int
    priority: int
    default_source: int
    senders: list[str]
    receivers: set[str]
    cycle_time_s: float | None
    send_type: str
    min_interval_s: float | None
    program: str
    comment: str
    signals: list[SignalSpec]
    multiplexer: SignalSpec | None = None
    checksum_byte: int | None = None
    has_counter: bool = False
    mux_values: frozenset[int] = frozenset()
    by_name: dict[str, SignalSpec] = field(default_factory=dict)
    encoder: Callable[[dict[str, float]], bytes] = field(default=None, repr=False)
    decoder: Callable[[bytes], dict[str, float]] = field(default=None, repr=False)


class Decoded(NamedTuple):
    """A decoded frame: message name, physical values, sender and destination address."""

    name: str
    values: dict[str, float]
    source: int | None
    destination: int | None


def _attr(obj, name: str, default=None):
    dbc = getattr(obj, "dbc", None)
    if dbc is None or name not in dbc.attributes:
        return default
    return dbc.attributes[name].value


def _compile_signal(sig) -> SignalSpec:
    if sig.byte_order != "little_endian":
        raise ValueError(f"signal {sig.name}: only little-endian (Intel) signals are used on these buses")
    scale, offset = float(sig.scale), float(sig.offset)
    raw_lo = -(1 << (sig.length - 1)) if sig.is_signed else 0
    raw_hi = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    lo = sig.minimum if sig.minimum is not None else raw_lo * scale + offset
    hi = sig.maximum if sig.maximum is not None else raw_hi * scale + offset
    choices = {int(k): str(v) for k, v in (sig.choices or {}).items()}
    comment = sig.comment if isinstance(sig.comment, str) else ""
    return SignalSpec(
        name=sig.name,
        start=sig.start,
        length=sig.length,
        signed=bool(sig.is_signed) or bool(sig.is_float),
        is_float=bool(sig.is_float),
        scale=scale,
        offset=offset,
        minimum=float(lo),
        maximum=float(hi),
        unit=sig.unit or "",
        comment=comment,
        choices=choices,
        mux_ids=frozenset(sig.multiplexer_ids) if sig.multiplexer_ids else None,
        is_multiplexer=bool(sig.is_multiplexer),
    )


def _compile_message(msg) -> MessageSpec:
    extended = bool(msg.is_extended_frame)
    key = j1939.pgn_of(msg.frame_id) if extended else msg.frame_id
    cycle = msg.cycle_time
    delay = _attr(msg, "GenMsgDelayTime", 0)
    program = _attr(msg, "ValveProgram", "Any")
    if isinstance(program, int):
        program = msg.dbc.attributes["ValveProgram"].definition.choices[program]
    signals = [_compile_signal(s) for s in msg.signals]
    spec = MessageSpec(
        name=msg.name,
        key=key,
        frame_id=msg.frame_id,
        is_extended=extended,
        length=msg.length,
        priority=j1939.priority_of(msg.frame_id) if extended else 0,
        default_source=j1939.source_of(msg.frame_id) if extended else 0,
        senders=list(msg.senders),
        receivers={r for s in msg.signals for r in s.receivers},
        cycle_time_s=cycle / 1000.0 if cycle else None,
        send_type=str(msg.send_type),
        min_interval_s=delay / 1000.0 if delay else None,
        program=str(program),
        comment=msg.comment if isinstance(msg.comment, str) else "",
        signals=signals,
    )
    for s in signals:
        spec.by_name[s.name] = s
        if s.is_multiplexer:
            spec.multiplexer = s
    spec.mux_values = frozenset(i for s in signals if s.mux_ids for i in s.mux_ids)
    checksum = spec.by_name.get("Checksum")
    if checksum is not None:
        if checksum.start % 8 or checksum.length != 8:
            raise ValueError(f"{msg.name}: Checksum must be one whole byte")
        spec.checksum_byte = checksum.start // 8
    spec.has_counter = "Counter" in spec.by_name
    spec.encoder = _on_first_call(spec, "encoder", build_encoder)
    spec.decoder = _on_first_call(spec, "decoder", build_decoder)
    return spec


def _on_first_call(spec: MessageSpec, name: str, build: Callable[[MessageSpec], Callable]) -> Callable:
    """A stand-in that compiles `spec`'s encoder or decoder when it is first used and puts it in its place:
    compiling all of a DBC's costs 0.1 s at start-up, and a node uses a few."""
    built: Callable | None = None

    def compile_now() -> Callable:
        nonlocal built
        if built is None:
            built = build(spec)
            setattr(spec, name, built)
        return built

    def first_call(arg):
        return compile_now()(arg)

    first_call.compile_now = compile_now   # what `Codec.compile_all` finds a stand-in by
    return first_call


def _check_copy(first: MessageSpec, copy: MessageSpec) -> None:
    """A second message on a PGN must be the first one again, for another sender (J1939 PGNs such as DM1 and
    AddressClaimed that many nodes send are spelt out per sender so that tools matching whole identifiers decode
    them)."""
    def layout(spec: MessageSpec) -> list:
        return [dataclasses.replace(g, comment="") for g in spec.signals]

    if copy.length != first.length or layout(copy) != layout(first):
        raise ValueError(f"{copy.name} shares PGN 0x{copy.key:X} with {first.name} but not its length and signals")


class Codec:
    """Encoder/decoder for one bus, built from one DBC file; per-sender copies of a message (`copies`) decode
    and encode as the message itself."""

    def __init__(self, database: cantools.database.Database, bus: str):
        self.bus = bus
        self.database = database
        self.messages: dict[str, MessageSpec] = {}
        self._by_key: dict[tuple[bool, int], MessageSpec] = {}
        self._routes: dict[int, tuple[MessageSpec, int | None, int | None]] = {}
        self.copies: dict[str, str] = {}   # a per-sender copy's name → the message it copies
        for msg in database.messages:
            spec = _compile_message(msg)
            first = self._by_key.get((spec.is_extended, spec.key))
            if first is not None:   # the same PGN from another sender: one message to us, spelt out for tools
                _check_copy(first, spec)
                self.copies[spec.name] = first.name
                continue
            self.messages[spec.name] = spec
            self._by_key[(spec.is_extended, spec.key)] = spec
        self.bitrate = int(_attr(database, "Baudrate", 250000))
        self.node_addresses = {
            node.name: int(node.dbc.attributes["NmStationAddress"].value)
            for node in database.nodes
            if node.dbc is not None and "NmStationAddress" in node.dbc.attributes
        }
        self._node_sources = frozenset(self.node_addresses.values())
        self._own: dict[int, bool] = {}

    def compile_all(self) -> None:
        """Build every message's encoder and decoder now, not at its first use: a real-time run does so before
        its clock starts, where a first use in the middle of a cycle would cost the cycle about a millisecond."""
        for spec in self.messages.values():
            for name in ("encoder", "decoder"):
                compile_now = getattr(getattr(spec, name), "compile_now", None)
                if compile_now is not None:
                    compile_now()

    @classmethod
    def load(cls, path: str | Path, bus: str | None = None) -> Codec:
        path = Path(path)
        return cls(load_database(path), bus or path.stem)

    def message(self, name: str) -> MessageSpec:
        try:
            return self.messages[name]
        except KeyError:
            raise UnknownMessageError(self.bus, name) from None

    def is_own(self, arbitration_id: int, is_extended: bool) -> bool:
        """Whether a frame is one of this bus's: a message of the DBC, from one of its nodes where the message
        carries a source address (J1939). Anything else is foreign: another ECU, a tester, a flood. Remembered
        per identifier (up to `MAX_OWN_IDS`, then forgotten: a flood of random identifiers costs no memory)."""
        key = arbitration_id if is_extended else ~arbitration_id
        own = self._own.get(key)
        if own is None:
            if len(self._own) >= MAX_OWN_IDS:
                self._own.clear()
            own = self._own[key] = self._is_own(arbitration_id, is_extended)
        return own

    def _is_own(self, arbitration_id: int, is_extended: bool) -> bool:
        key = j1939.pgn_of(arbitration_id) if is_extended else arbitration_id
        if (is_extended, key) not in self._by_key:
            return False
        return not is_extended or (arbitration_id & 0xFF) in self._node_sources

    def lookup(self, arbitration_id: int, is_extended: bool) -> MessageSpec:
        key = j1939.pgn_of(arbitration_id) if is_extended else arbitration_id
        spec = self._by_key.get((is_extended, key))
        if spec is None:
            raise UnknownFrameError(self.bus, arbitration_id, is_extended)
        return spec

    # -- encoding ---------------------------------------------------------------

    def arbitration_id(self, spec: MessageSpec, source: int | None = None, destination: int | None = None,
                       priority: int | None = None) -> int:
        if not spec.is_extended:
            return spec.frame_id
        return j1939.make_id(
            spec.priority if priority is None else priority,
            spec.key,
            spec.default_source if source is None else source,
            j1939.GLOBAL_ADDRESS if destination is None else destination,
        )

    def encode(self, name: str, values: dict[str, float]) -> bytes:
        """Pack physical values into the message's data bytes (checksum filled in)."""
        return self.message(name).encoder(values)

    def encode_frame(self, name: str, values: dict[str, float], *, source: int | None = None,
                     destination: int | None = None, priority: int | None = None,
                     timestamp: float = 0.0) -> can.Message:
        spec = self.message(name)
        return can.Message(
            timestamp=timestamp,
            arbitration_id=self.arbitration_id(spec, source, destination, priority),
            is_extended_id=spec.is_extended,
            data=self.encode(name, values),
        )

    # -- decoding ---------------------------------------------------------------

    def _route(self, arbitration_id: int, is_extended: bool) -> tuple[MessageSpec, int | None, int | None]:
        spec = self.lookup(arbitration_id, is_extended)
        if is_extended:
            route = (spec, j1939.source_of(arbitration_id), j1939.destination_of(arbitration_id))
        else:
            route = (spec, None, None)
        # at most (messages x 256 source addresses x destinations) entries, only for identifiers in the DBC
        self._routes[arbitration_id if is_extended else ~arbitration_id] = route
        return route

    def route(self, arbitration_id: int, is_extended: bool) -> tuple[MessageSpec, int | None, int | None]:
        """The message of an identifier, with its sender and destination address; `UnknownFrameError` if none."""
        route = self._routes.get(arbitration_id if is_extended else ~arbitration_id)
        return route if route is not None else self._route(arbitration_id, is_extended)

    def decode(self, arbitration_id: int, data: bytes, is_extended: bool) -> Decoded:
        spec, source, destination = self.route(arbitration_id, is_extended)
        return Decoded(spec.name, spec.decoder(data), source, destination)

    def decode_message(self, msg: can.Message) -> Decoded:
        return self.decode(msg.arbitration_id, bytes(msg.data), msg.is_extended_id)


@functools.cache
def machine_codec() -> Codec:
    """Codec for the machine bus (crane.dbc), built once per process (it is read-only but for its route cache)."""
    return Codec.load(MACHINE_DBC, "machine")


@functools.cache
def rig_codec() -> Codec:
    """Codec for the rig I/O bus (rig.dbc), built once per process."""
    return Codec.load(RIG_DBC, "rig")


def bus_codecs() -> dict[str, Codec]:
    """The codec of each bus by its role, as every node and reader takes them."""
    return {"machine": machine_codec(), "rig": rig_codec()}
