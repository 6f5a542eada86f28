"""The service tool's side of a valve's parameter and unlock protocol, as a node.

Operations are queued (`unlock`, `get`, `set`, `commit`, `restore_defaults`,
`lock`, or a raw `send_key`) and run one at a time: each request waits for the
valve's response (matched by the echoed counter) or a time-out. A value outside
the DBC's range is refused by the client itself, as the codec cannot encode
it, in its turn. Results land in `results` in the order the operations were
queued, as `Result(op, name, status, value)`, the status named as in the
DBC's value tables (or "Timeout"); an unknown parameter name raises
`UnknownParameter` when queued. Being a node, the client runs in lockstep
next to emulated valves, or in real time against real ones.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import IntEnum

from cranehil.dbc.codec import Codec, Decoded
from cranehil.dbc.security import service_key
from cranehil.dbc.vocabulary import ParamCommand, ParamStatus, UnlockResult, UnlockStep
from cranehil.runtime.node import Node

CMD = {"get": ParamCommand.Get, "set": ParamCommand.Set, "commit": ParamCommand.Commit,
       "restore_defaults": ParamCommand.RestoreDefaults}
TIMEOUT = "Timeout"


def _name(table: type[IntEnum], value: float) -> str:
    """The DBC's name of a decoded table value, or the value itself where the table has none."""
    try:
        return table(int(value)).name
    except ValueError:
        return str(value)


class UnknownParameter(KeyError):
    """A parameter name the valve's DBC does not have."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True)
class Result:
    op: str
    name: str | None
    status: str
    value: float | None = None


class ServiceClient(Node):
    period_s = 0.01

    def __init__(self, codecs: dict[str, Codec], valve_number: int, *, timeout_s: float = 0.5,
                 name: str = "ServiceTool"):
        super().__init__(name, codecs, codecs["machine"].node_addresses["ServiceTool"])
        self.n = valve_number
        self.timeout_s = timeout_s
        spec = codecs["machine"].message(f"ParamRequest_{valve_number}")
        self.param_ids = {s.name: next(iter(s.mux_ids)) for s in spec.signals if s.mux_ids}
        self.param_ranges = {s.name: (s.minimum, s.maximum) for s in spec.signals if s.mux_ids}
        self.queue: deque[tuple] = deque()
        self.results: list[Result] = []
        self._pending: tuple | None = None
        self._sent_at = 0.0
        self._counter = 0
        self.subscribe("machine", f"ParamResponse_{valve_number}", handler=self._on_param)
        self.subscribe("machine", f"ServiceUnlockResponse_{valve_number}", handler=self._on_unlock)

    # -- the operations -------------------------------------------------------------

    def unlock(self) -> None:
        self.queue.append(("unlock", None, None))

    def send_key(self, key: int) -> None:
        """Ask for a seed, then answer with `key` whatever the seed (for testing refusal)."""
        self.queue.append(("send_key", None, key))

    def lock(self) -> None:
        self.queue.append(("lock", None, None))

    def known(self, name: str) -> str:
        """`name`, if the valve has such a parameter; else `UnknownParameter`."""
        if name not in self.param_ids:
            raise UnknownParameter(f"valve {self.n} has no parameter {name!r} (parameters: "
                                   f"{', '.join(self.param_ids)})")
        return name

    def get(self, name: str) -> None:
        self.queue.append(("get", self.known(name), None))

    def set(self, name: str, value: float) -> None:
        """Queue a write; a value outside the DBC's range is refused, without a frame, in its turn."""
        lo, hi = self.param_ranges[self.known(name)]
        self.queue.append(("set" if lo <= value <= hi else "refuse", name, value))

    def commit(self) -> None:
        self.queue.append(("commit", "ActiveProgram", None))

    def restore_defaults(self) -> None:
        self.queue.append(("restore_defaults", "ActiveProgram", None))

    @property
    def idle(self) -> bool:
        return self._pending is None and not self.queue

    # -- protocol -----------------------------------------------------------------

    def _next_counter(self) -> int:
        self._counter = (self._counter + 1) & 0xF
        return self._counter

    def _send_unlock(self, step: int, key: int = 0) -> None:
        self.send("machine", f"ServiceUnlockRequest_{self.n}", {"Step": step, "Counter": self._next_counter(),
                                                                 "Key": key})

    def _start(self, op: tuple, now: float) -> None:
        kind, name, value = op
        self._pending, self._sent_at = op, now
        if kind == "refuse":
            self._pending = ("set", name, value)
            self._finish(ParamStatus.OutOfRange.name, value)
        elif kind in ("unlock", "send_key"):
            self._send_unlock(UnlockStep.RequestSeed)
        elif kind == "lock":
            self._send_unlock(UnlockStep.Lock)
        else:
            pid = self.param_ids[name]
            lo, hi = self.param_ranges[name]   # a get carries a placeholder the codec can encode
            values = {"Command": CMD[kind], "Counter": self._next_counter(), "ParamId": pid,
                      name: (lo + hi) / 2 if value is None else value}
            self.send("machine", f"ParamRequest_{self.n}", values)

    def _finish(self, status: str, value: float | None = None) -> None:
        kind, name, _ = self._pending
        self.results.append(Result(kind, name, status, value))
        self._pending = None

    def _on_param(self, decoded: Decoded, now: float) -> None:
        v = decoded.values
        if self._pending is None or self._pending[0] not in CMD or int(v["Counter"]) != self._counter:
            return
        name = self._pending[1]
        self._finish(_name(ParamStatus, v["Status"]), v.get(name))

    def _on_unlock(self, decoded: Decoded, now: float) -> None:
        v = decoded.values
        if self._pending is None or int(v["Counter"]) != self._counter:
            return
        result = _name(UnlockResult, v["Result"])
        kind, _, key = self._pending
        if result == UnlockResult.Seed.name and kind in ("unlock", "send_key"):
            self._sent_at = now
            self._send_unlock(UnlockStep.SendKey, service_key(int(v["Seed"])) if kind == "unlock" else key)
        else:
            self._finish(result)

    def step(self, now: float) -> None:
        if self._pending is not None and now - self._sent_at > self.timeout_s:
            self._finish(TIMEOUT)
        if self._pending is None and self.queue:
            self._start(self.queue.popleft(), now)
