"""The reference outside controller (`tools/reference_controller.py`) loaded as the file a user copies, not as part
of cranehil, and served in a thread on its own python-can virtual buses, as another program would be."""

from __future__ import annotations

import importlib.util
import itertools
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType

import can

ROOT = Path(__file__).resolve().parents[2]
SOURCE = ROOT / "tools" / "reference_controller.py"
CASES = Path(__file__).resolve().parent / "reference_cases"
_channels = itertools.count()


def load() -> ModuleType:
    spec = importlib.util.spec_from_file_location("reference_controller", SOURCE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@contextmanager
def serving(runs: int) -> Iterator[tuple[str, str]]:
    """The reference controller serving `runs` lockstep runs on fresh virtual channels: their names (machine, rig)
    for the rig's `--bus`/`--rig-bus`. Its buses are open before the rig sends its first tick."""
    ref = load()
    n = next(_channels)
    names = (f"outside-{n}-machine", f"outside-{n}-rig")
    bus, rig_bus = (can.Bus(interface="virtual", channel=c) for c in names)
    errors: list[BaseException] = []

    def serve() -> None:
        try:
            participant = ref.Lockstep(ref.Machine(ROOT / "dbc" / "crane.dbc"), bus, rig_bus, ROOT / "dbc" / "rig.dbc",
                                       timeout_s=20.0)
            for _ in range(runs):
                participant.run()
        except BaseException as exc:   # handed to the test
            errors.append(exc)

    thread = threading.Thread(target=serve, daemon=True, name="reference-controller")
    thread.start()
    try:
        yield f"virtual:{names[0]}", f"virtual:{names[1]}"
        thread.join(30.0)
        assert not thread.is_alive(), "the reference controller did not see the rig stop"
        if errors:
            raise errors[0]
    finally:
        bus.shutdown()
        rig_bus.shutdown()
