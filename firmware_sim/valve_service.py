"""The valve's service side: its parameter set loaded at power-up, the parameter service (get, set, commit,
restore defaults over ParamRequest / ParamResponse) and the seed-and-key unlock (ServiceUnlockRequest /
Response), which also lets the unlocked service tool command the valve (the calibration drives the spool) until
its session ends.

One `ValveService` lives from one power-up to the next (what it holds is the valve's RAM: the staged
parameters, the unlock state, the session). It owns the parameter set, the access control and the store; it
answers through the `respond` it is given, tells the valve to apply a new consistent set (`on_applied`), and
whom to take commands from besides the controller (`on_session`). No I/O of its own but the store's file.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cranehil.dbc.codec import Decoded
from cranehil.dbc.errors import ProtocolError, SignalRangeError
from cranehil.dbc.vocabulary import ParamCommand, ParamStatus, UnlockResult, UnlockStep
from cranehil.runtime.frame import AnyFrame

from .param_store import ParamStore, ParamStoreError
from .parameters import ValveParameters
from .service_access import ServiceAccess

Respond = Callable[[str, dict[str, float]], object]   # respond(message name, values): sent on the machine bus


class ValveService:
    def __init__(self, number: int, params: ValveParameters, store: ParamStore | None, rng: np.random.Generator, *,
                 respond: Respond, on_applied: Callable[[], None], on_session: Callable[[int | None], None]):
        """Loads the committed set from `store` into `params` (a parameter fault when it is unusable)."""
        self.number = number
        self.params = params
        self.store = store
        self.access = ServiceAccess(rng)
        self._respond_with = respond
        self._on_applied = on_applied
        self._on_session = on_session
        self.tool: int | None = None   # the source address of the unlocked service session, if any
        self.param_fault_reason = ""
        self.param_fault = self._load()

    def _load(self) -> bool:
        """Load the committed set; True (parameter fault, defaults in use; `param_fault_reason` says why) if it
        is unusable."""
        if self.store is None:
            return False
        try:
            stored = self.store.load()
        except ParamStoreError as exc:
            self.param_fault_reason = str(exc)
            return True
        if stored is None:
            return False
        values, version = stored
        merged = {**self.params.defaults, **values}
        problem = self.params.validate(merged)
        if problem is not None:
            self.param_fault_reason = str(problem)
            return True
        self.params.values, self.params.version = merged, version
        return False

    def _respond(self, request: dict[str, float], status: int, pid: int, value: float) -> None:
        name = self.params.defs[pid].name
        self._respond_with(f"ParamResponse_{self.number}", {
            "Status": status, "Counter": int(request["Counter"]), "ParamId": pid, name: value,
            "ParamSetVersion": self.params.version % 256})

    def on_param(self, decoded: Decoded, now: float) -> None:
        """A ParamRequest: answered, anything but a get only while unlocked."""
        req = decoded.values
        cmd, pid = int(req["Command"]), int(req["ParamId"])
        status, value = self.params.get(pid)
        if cmd != ParamCommand.Get:
            if not self.access.unlocked:
                status = ParamStatus.Locked
            elif cmd == ParamCommand.Set:
                status = self.params.set(pid, req[self.params.defs[pid].name])
                if status == ParamStatus.Ok and self.params.validate() is None:
                    self._on_applied()  # live at once; an inconsistent set (a flow curve half
                    # written) stays staged and the last consistent one keeps running
            elif cmd == ParamCommand.Commit:
                status = self._commit()
            elif cmd == ParamCommand.RestoreDefaults:
                self.params.restore_defaults()
                self._on_applied()
            else:
                status = ParamStatus.BadRequest
            value = self.params.values[self.params.defs[pid].name]
        self._respond(req, status, pid, value)

    def _commit(self) -> int:
        """The `ParamStatus` of committing the parameter set."""
        if self.params.validate() is not None:
            return ParamStatus.CommitFailed
        version = self.params.version + 1
        if self.store is not None:
            try:
                self.store.commit(self.params.values, version)
            except ParamStoreError:
                return ParamStatus.CommitFailed
        self.params.version = version
        self.param_fault = False
        return ParamStatus.Ok

    def on_rejected(self, exc: ProtocolError, msg: AnyFrame) -> None:
        """A parameter request the codec refused: a set with a value outside the parameter's range is answered,
        the value left as it was."""
        if isinstance(exc, SignalRangeError) and exc.signal != "ParamId":
            data = bytes(msg.data)
            pid = data[1]
            if pid in self.params.defs:
                self._respond({"Counter": data[0] >> 4}, ParamStatus.OutOfRange, pid, self.params.get(pid)[1])

    def on_unlock(self, decoded: Decoded, now: float) -> None:
        """A ServiceUnlockRequest: seed, key or lock; the tool that unlocked the valve may command it too (the
        calibration drives the spool) until the session ends: its own lock, or a request that locks the valve
        again."""
        req = decoded.values
        step, seed = int(req["Step"]), 0
        if step == UnlockStep.RequestSeed:
            result, seed = self.access.request_seed(now)
        elif step == UnlockStep.SendKey:
            result = self.access.send_key(int(req["Key"]), now)
        else:
            result = self.access.lock()
        if result == UnlockResult.Granted:
            self.tool = decoded.source
        elif not self.access.unlocked:
            self.tool = None
        self._on_session(self.tool)
        self._respond_with(f"ServiceUnlockResponse_{self.number}", {
            "Result": result, "Counter": int(req["Counter"]), "Seed": seed, "AttemptsLeft": self.access.attempts_left})
