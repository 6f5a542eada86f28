"""Shared test wiring: codecs and ports on a private virtual channel; Python in a child process; well-formed
frames of any machine-bus message from its DBC sender or any other."""

import functools
import math
import subprocess
import sys
import uuid

import can
import cantools
import pytest

from cranehil.dbc import MACHINE_DBC
from cranehil.dbc.codec import bus_codecs
from cranehil.runtime.busspec import open_bus, parse_bus_spec
from cranehil.runtime.port import BusPort

CODECS = bus_codecs()


OPEN: list[BusPort] = []


def private_ports(tag: str | None = None) -> dict[str, BusPort]:
    """Ports on fresh virtual channels; closed by the autouse fixture in conftest.py."""
    tag = tag or uuid.uuid4().hex
    ports = {bus: BusPort(bus, open_bus(parse_bus_spec(f"virtual:{tag}-{bus}"))) for bus in ("machine", "rig")}
    OPEN.extend(ports.values())
    return ports


def python_c(code: str, *prefix: str) -> subprocess.CompletedProcess:
    """`code` (after `import os`) in a fresh Python, run through `prefix` (chrt, setpriv) if given."""
    return subprocess.run([*prefix, sys.executable, "-c", "import os\n" + code], capture_output=True, text=True,
                          timeout=60, check=False)


FIFO_ALLOWED = python_c("os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))").returncode == 0
needs_fifo = pytest.mark.skipif(not FIFO_ALLOWED, reason="this process may not use SCHED_FIFO (CI runs as root)")


def in_range_values(spec, fraction: float, counter: int = 0) -> dict[str, float]:
    """Values of every signal of `spec` (a codec `MessageSpec`) at `fraction` (0..1) of its DBC range, on the raw
    grid (a value table: its members in order; a multiplexed message: its first page); `counter` as the rolling
    counter where the message has one. Encoded, they pass every check of the codec."""
    page = min(spec.mux_values) if spec.multiplexer is not None else None
    values: dict[str, float] = {}
    for s in spec.signals:
        if s.name == "Checksum" or (s.mux_ids is not None and page not in s.mux_ids):
            continue
        if s.name == "Counter":
            values[s.name] = counter
        elif s.is_multiplexer:
            values[s.name] = page
        elif s.choices:
            members = sorted(s.choices)
            values[s.name] = members[round(fraction * (len(members) - 1))]
        elif s.is_float:
            values[s.name] = s.minimum + fraction * (s.maximum - s.minimum)
        else:
            lo, hi = math.ceil((s.minimum - s.offset) / s.scale), math.floor((s.maximum - s.offset) / s.scale)
            values[s.name] = round(lo + fraction * (hi - lo)) * s.scale + s.offset
    return values


STRANGER = 0x99   # no node of the DBC


@functools.cache
def machine_dbc() -> tuple[cantools.database.Database, dict[str, int]]:
    """The machine bus's DBC as cantools reads it (not the codec's reading of it), and its nodes' addresses."""
    db = cantools.database.load_file(str(MACHINE_DBC))
    return db, {n.name: int(n.dbc.attributes["NmStationAddress"].value) for n in db.nodes
                if n.dbc is not None and "NmStationAddress" in n.dbc.attributes}


def dbc_senders(name: str) -> set[int]:
    """The addresses of the nodes the DBC has sending machine-bus message `name`."""
    db, addresses = machine_dbc()
    return {addresses[s] for s in db.get_message_by_name(name).senders}


def wrong_senders(name: str) -> list[int]:
    """Every node of the machine bus the DBC does not have sending `name`, and a stranger."""
    return [*sorted(set(machine_dbc()[1].values()) - dbc_senders(name)), STRANGER]


def frame_of(name: str, fraction: float, source: int, counter: int = 0) -> can.Message:
    """A well-formed frame of machine-bus message `name` from `source`, its values `in_range_values`."""
    codec = CODECS["machine"]
    spec = codec.message(name)
    return can.Message(arbitration_id=codec.arbitration_id(spec, source), is_extended_id=spec.is_extended,
                       data=codec.encode(name, in_range_values(spec, fraction, counter)))


def assert_takes_only_from_the_dbc_sender(node, name: str) -> None:
    """After a frame of machine-bus message `name` from the DBC's sender, the same message from every other node
    of the bus and from a stranger, saying something else, leaves what `node` holds as it was; each is counted as
    foreign."""
    sub = node.subscription("machine", name)
    right = min(dbc_senders(name))
    node.handle_frame("machine", frame_of(name, 0.25, right))
    held = dict(sub.values)
    assert sub.source == right and sub.count == 1
    wrong = wrong_senders(name)
    assert CODECS["machine"].decode_message(frame_of(name, 0.75, STRANGER)).values != held   # they say otherwise
    for k, source in enumerate(wrong, start=1):
        node.handle_frame("machine", frame_of(name, 0.75, source, k % 16))
    assert sub.values == held and sub.source == right and sub.count == 1
    assert sub.foreign == len(wrong)
