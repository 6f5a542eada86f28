"""The valve's service side: its parameter set loaded at power-up, the parameter service (get, set, commit,
restore defaults over ParamRequest / ParamResponse) and the seed-and-key unlock (ServiceUnlockRequest /
Response), which also lets the unlocked service tool command the valve (the calibration drives the spool) until
its session ends. A mixin of `ValveNode`, whose state (parameters, access, store, subscriptions) it works on."""

from __future__ import annotations

from cranehil.dbc.codec import Decoded
from cranehil.dbc.errors import ProtocolError, SignalRangeError
from cranehil.dbc.vocabulary import ParamCommand, ParamStatus, UnlockResult, UnlockStep
from cranehil.runtime.frame import AnyFrame

from .param_store import ParamStoreError


class ValveService:
    """The parameter service and the unlock exchange of a `ValveNode`."""

    def _load_parameters(self) -> bool:
        """Load the committed set; True (parameter fault, defaults in use; `param_fault_reason` says why) if it
        is unusable."""
        self.param_fault_reason = ""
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
        self.send("machine", f"ParamResponse_{self.settings.number}", {
            "Status": status, "Counter": int(request["Counter"]), "ParamId": pid, name: value,
            "ParamSetVersion": self.params.version % 256})

    def _on_param(self, decoded: Decoded, now: float) -> None:
        req = decoded.values
        cmd, pid = int(req["Command"]), int(req["ParamId"])
        status, value = self.params.get(pid)
        if cmd != ParamCommand.Get:
            if not self.access.unlocked:
                status = ParamStatus.Locked
            elif cmd == ParamCommand.Set:
                status = self.params.set(pid, req[self.params.defs[pid].name])
                if status == ParamStatus.Ok and self.params.validate() is None:
                    self._apply_parameters()  # live at once; an inconsistent set (a flow curve half
                    # written) stays staged and the last consistent one keeps running
            elif cmd == ParamCommand.Commit:
                status = self._commit()
            elif cmd == ParamCommand.RestoreDefaults:
                self.params.restore_defaults()
                self._apply_parameters()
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

    def _param_rejected(self, exc: ProtocolError, msg: AnyFrame) -> None:
        """A parameter request the codec refused: a set with a value outside the parameter's range is answered,
        the value left as it was."""
        if isinstance(exc, SignalRangeError) and exc.signal != "ParamId":
            data = bytes(msg.data)
            pid = data[1]
            if pid in self.params.defs:
                self._respond({"Counter": data[0] >> 4}, ParamStatus.OutOfRange, pid, self.params.get(pid)[1])

    def _on_unlock(self, decoded: Decoded, now: float) -> None:
        req = decoded.values
        step, seed = int(req["Step"]), 0
        if step == UnlockStep.RequestSeed:
            result, seed = self.access.request_seed(now)
        elif step == UnlockStep.SendKey:
            result = self.access.send_key(int(req["Key"]), now)
        else:
            result = self.access.lock()
        # the service tool that unlocked the valve may command it too (the calibration drives the spool), until
        # the session ends: its own lock, or a request that locks the valve again
        if result == UnlockResult.Granted:
            self._service_tool = decoded.source
        elif not self.access.unlocked:
            self._service_tool = None
        tool = (self._service_tool,) if self._service_tool is not None else ()
        self._avc.sources = self._jvr.sources = frozenset({self._controller, *tool})
        self.send("machine", f"ServiceUnlockResponse_{self.settings.number}", {
            "Result": result, "Counter": int(req["Counter"]), "Seed": seed, "AttemptsLeft": self.access.attempts_left})
