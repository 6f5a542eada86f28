"""Shared test wiring: codecs and ports on a private virtual channel."""

import uuid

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
