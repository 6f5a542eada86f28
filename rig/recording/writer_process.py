"""A `Recording` written by a forked writer process, off the nodes' tick.

Encoding, decoding and compressing every frame twice costs the recorder more
than any other node; a forked child does it on another core while the nodes
run. The node's entries go down a pipe in batches of about a thousand (a full
pipe makes the node wait: the writer falls behind by a pipe's worth at most);
the child writes them to the `Recording` it builds on the parent's open file
and reports a stopped recording (a full disk) back, which `poll` picks up. The
file is the same as one written in the process. The child ignores SIGINT and
SIGTERM: the parent's close finishes the file, and if the parent dies (even by
SIGKILL, or in the middle of a send) the pipe's end-of-file makes the child
finish it with every entry it received whole. Behind a real-time run the
child runs at a lower priority (nice +10). The parent's objects are frozen
for the fork (`gc.freeze`), so that the child's garbage collections do not
copy the pages they share.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import select
import signal
import time
from collections.abc import Callable
from multiprocessing.connection import Connection

from cranehil.runtime.priority import background_priority
from cranehil.runtime.runner import frozen_heap

from .mcap_layout import Entry, Recording, RecordingError

CLOSE_TIMEOUT_S = 120.0
SEND_EVERY_ENTRIES = 1024  # a few tenths of a simulated second of the rig's traffic per pipe write
POLL_EVERY_S = 0.05   # `poll` looks at the pipe at most this often (wall clock): a look every tick cost a run 3 %


def can_fork() -> bool:
    return "fork" in multiprocessing.get_all_start_methods()


def _serve(make: Callable[[], Recording], inbox: Connection, inbox_tx: Connection, outbox: Connection,
           niced: bool) -> None:
    """The child: apply the parent's calls to the recording until close (or the parent's end of the pipe)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if niced:
        background_priority()   # where it shares a core with real-time cycles, they go first
    inbox_tx.close()  # the parent's end: once the parent is gone, recv() sees end-of-file
    recording = make()
    reported = False
    while True:
        try:
            op, args = inbox.recv()
        except Exception:  # end of file, or a message cut short by a parent that died mid-send
            op, args = "close", ()
        if op == "close":
            recording.close()
            with contextlib.suppress(OSError):   # nobody to tell when the parent is gone
                outbox.send(("closed", recording.error))
            return
        getattr(recording, op)(*args)
        if recording.error is not None and not reported:
            with contextlib.suppress(OSError):
                outbox.send(("error", recording.error))
            reported = True


class RecordingProcess:
    def __init__(self, make: Callable[[], Recording], name: str, niced: bool = False):
        """Forks the writer, which calls `make()` to start the file; `name` is what errors call the recording;
        `niced`: the writer runs at a lower priority (behind a real-time run's cycles)."""
        self.name = name
        self.error: RecordingError | None = None
        self._finished = False
        self._pending: list[Entry] = []
        self._pending_s = 0.0
        ctx = multiprocessing.get_context("fork")
        inbox, self._tx = ctx.Pipe(duplex=False)
        self._rx, outbox = ctx.Pipe(duplex=False)
        self._readable = select.poll()   # one poll object: Connection.poll builds a selector per call
        self._readable.register(self._rx.fileno(), select.POLLIN)
        self._child = ctx.Process(target=_serve, args=(make, inbox, self._tx, outbox, niced), name="cranehil-recording",
                                  daemon=False)
        with frozen_heap():   # the child's collections then leave the parent's objects, and their shared pages, alone
            self._child.start()
        inbox.close()
        outbox.close()
        self._closed = False
        self._next_poll_s = 0.0

    def _call(self, op: str, *args) -> None:
        if self.error is not None:
            return
        self._poll()
        try:
            self._tx.send((op, args))
        except OSError:
            self._died()

    def _poll(self) -> None:
        while self.error is None and self._readable.poll(0):
            try:
                _, self.error = self._rx.recv()
            except EOFError:
                self._died()

    def _died(self) -> None:
        self._child.join(5.0)
        self.error = RecordingError(f"{self.name}: the writer process died (exit status {self._child.exitcode}); "
                                    f"what was written before is kept (`cranehil recover` makes the file whole)")

    def write(self, entries: list[Entry], now_s: float) -> None:
        self._pending.extend(entries)
        self._pending_s = now_s
        if len(self._pending) >= SEND_EVERY_ENTRIES:
            self._send_pending()

    def _send_pending(self) -> None:
        if self._pending:
            self._call("write", self._pending, self._pending_s)
            self._pending = []

    def note(self, text: str, time_ns: int) -> None:
        self._send_pending()
        self._call("note", text, time_ns)

    def flush(self, now_s: float) -> None:
        self._send_pending()
        self._call("flush", now_s)

    def poll(self) -> RecordingError | None:
        """The writer's error, if it has reported one: the pipe is looked at once every `POLL_EVERY_S` at most
        (and before every hand-over), so a report may take that long to be seen."""
        now = time.monotonic()
        if self.error is None and not self._closed and now >= self._next_poll_s:
            self._next_poll_s = now + POLL_EVERY_S
            self._poll()
        return self.error

    def close(self) -> None:
        """Finish the file: the writer takes every entry sent, writes the summary and exits."""
        if self._closed:
            return
        self._closed = True
        self._send_pending()
        with contextlib.suppress(OSError):  # it is gone already; below finds out how
            self._tx.send(("close", ()))
        self._tx.close()
        while self._rx.poll(CLOSE_TIMEOUT_S):
            try:
                kind, error = self._rx.recv()
            except EOFError:
                break
            self.error = self.error or error
            if kind == "closed":
                self._finished = True
                break
        self._child.join(CLOSE_TIMEOUT_S)
        if not self._finished and self.error is None:
            if self._child.is_alive():
                self._child.kill()
                self._child.join()
            self._died()
        self._rx.close()
