"""Shared test wiring: codecs and ports on a private virtual channel; Python in a child process."""

import subprocess
import sys
import uuid

import pytest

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
