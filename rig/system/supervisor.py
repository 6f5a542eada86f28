"""Supervision of a rig split over processes: start each node's process, know when they are ready, notice
one that dies, and shut them down cleanly.

Each child is `python -m cranehil node NAME …`; a reader thread per child
collects its stdout lines (`ready NAME`, the operator's metrics) so a child
can never block on a full pipe. A child that exits with a non-zero status
while the run goes on is reported by name and status (`NodeDied`). Stopping
sends SIGTERM to every node but the recorder first, then to the recorder, so
that it records the others' last frames and finishes its file; a child that
ignores SIGTERM is killed after a grace time.
"""

from __future__ import annotations

import contextlib
import json
import queue
import signal
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field


class NodeDied(RuntimeError):
    def __init__(self, name: str, status: int):
        self.name, self.status = name, status
        how = f"killed by signal {-status}" if status < 0 else f"exit status {status}"
        super().__init__(f"node {name} died ({how})")


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    lines: queue.Queue = field(default_factory=queue.Queue)
    ready: bool = False
    result: dict | None = None


def _read(child: Child) -> None:
    for line in child.proc.stdout:
        child.lines.put(line.rstrip("\n"))


class Supervisor:
    def __init__(self, argv_for: Callable[[str], list[str]], names: list[str]):
        self.children: dict[str, Child] = {}
        self._checked = -1.0
        for name in names:
            proc = subprocess.Popen(argv_for(name), stdout=subprocess.PIPE, text=True, bufsize=1)
            child = Child(name, proc)
            threading.Thread(target=_read, args=(child,), daemon=True, name=f"read-{name}").start()
            self.children[name] = child

    def _drain(self) -> None:
        for child in self.children.values():
            while True:
                try:
                    line = child.lines.get_nowait()
                except queue.Empty:
                    break
                if line == f"ready {child.name}":
                    child.ready = True
                elif line.startswith("{"):
                    with contextlib.suppress(json.JSONDecodeError):
                        child.result = json.loads(line)

    def check(self) -> None:
        """Raise NodeDied for a child that has exited with a non-zero status."""
        now = time.monotonic()
        if now - self._checked < 0.05:  # called on every wait for frames: poll the children at most at 20 Hz
            return
        self._checked = now
        self._drain()
        for child in self.children.values():
            status = child.proc.poll()
            if status not in (None, 0):
                raise NodeDied(child.name, status)

    def wait_ready(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not all(c.ready for c in self.children.values()):
            self.check()
            for child in self.children.values():
                if child.proc.poll() == 0 and not child.ready:
                    raise NodeDied(child.name, 0)
            if time.monotonic() > deadline:
                late = [c.name for c in self.children.values() if not c.ready]
                raise TimeoutError(f"nodes not ready within {timeout_s:g} s: {', '.join(late)}")
            time.sleep(0.05)

    def wait(self, timeout_s: float) -> dict[str, int]:
        """Wait for every child to end; the exit statuses by name (None for one still running)."""
        deadline = time.monotonic() + timeout_s
        for child in self.children.values():
            with contextlib.suppress(subprocess.TimeoutExpired):
                child.proc.wait(max(deadline - time.monotonic(), 0.0))
        self._drain()
        return {name: c.proc.poll() for name, c in self.children.items()}

    def stop(self, grace_s: float = 30.0) -> dict[str, int]:
        """SIGTERM the nodes, then the recorder; kill what is still running after `grace_s` each."""
        others = [c for c in self.children.values() if c.name != "Recorder"]
        recorder = [c for c in self.children.values() if c.name == "Recorder"]
        for group in (others, recorder):
            for child in group:
                if child.proc.poll() is None:
                    child.proc.send_signal(signal.SIGTERM)
            deadline = time.monotonic() + grace_s
            for child in group:
                try:
                    child.proc.wait(max(deadline - time.monotonic(), 0.1))
                except subprocess.TimeoutExpired:
                    child.proc.kill()
                    child.proc.wait()
        self._drain()
        return {name: c.proc.returncode for name, c in self.children.items()}

    def result(self, name: str) -> dict | None:
        self._drain()
        child = self.children.get(name)
        return child.result if child else None
