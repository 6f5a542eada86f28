"""The rig's two buses opened by name: the machine bus (crane.dbc) and the rig I/O bus (rig.dbc); their codecs
are `cranehil.dbc.codec.bus_codecs()`.

A bare `virtual` becomes the channel `PREFIX-machine` or `PREFIX-rig`, so the
two roles never share an embedded bus by accident. If the second bus cannot be
opened the first is closed again; leaving the `with` block closes both.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from cranehil.dbc.codec import bus_codecs
from cranehil.runtime.busspec import open_bus, parse_bus_spec
from cranehil.runtime.port import BusPort


@contextmanager
def bus_ports(machine: str | None, rig: str | None, prefix: str = "cranehil",
              roles: tuple[str, ...] = ("machine", "rig")) -> Iterator[dict[str, BusPort]]:
    """Ports on the machine and the rig bus (those of `roles`), by role; names as `parse_bus_spec` reads them
    (None: python-can's own configuration)."""
    ports: dict[str, BusPort] = {}
    try:
        for role, name in (("machine", machine), ("rig", rig)):
            if role in roles:
                bitrate = bus_codecs()[role].bitrate   # an adapter is set to it, a controller checked against it
                ports[role] = BusPort(role, open_bus(parse_bus_spec(name, f"{prefix}-{role}"), bitrate))
        yield ports
    finally:
        for port in ports.values():
            port.close()
