"""The rig's two buses opened by name: separate embedded buses per role, only the roles asked for, all closed on
the way out, and the first closed again when the second cannot be opened."""

import can
import pytest

from cranehil.rig.system import buses
from cranehil.rig.system.buses import bus_ports
from cranehil.runtime.busspec import BusSpecError
from cranehil.runtime.port import BusPort


def test_a_bare_virtual_bus_is_one_per_role_and_closed_on_exit():
    with bus_ports("virtual", "virtual", "test-buses") as ports, \
            can.Bus(interface="virtual", channel="test-buses-rig", receive_own_messages=False) as listener:
        assert set(ports) == {"machine", "rig"}
        ports["machine"].bus.send(can.Message(arbitration_id=0x123, data=b"\x01"))
        ports["rig"].bus.send(can.Message(arbitration_id=0x456, data=b"\x02"))
        got = listener.recv(1.0)
        assert got is not None and got.arbitration_id == 0x456   # the machine frame went elsewhere
        assert listener.recv(0.05) is None
    assert all(p.bus._is_shutdown for p in ports.values())


def test_only_the_roles_asked_for_are_opened():
    with bus_ports("virtual", "virtual", "test-roles", ("machine",)) as ports:
        assert set(ports) == {"machine"}


def test_the_first_bus_is_closed_when_the_second_cannot_be_opened(monkeypatch):
    opened = []

    def spy(role, bus):
        opened.append(bus)
        return BusPort(role, bus)

    monkeypatch.setattr(buses, "BusPort", spy)
    with pytest.raises(BusSpecError, match="socketcan"), buses.bus_ports("virtual", "socketcan", "test-fail"):
        pass
    assert len(opened) == 1 and opened[0]._is_shutdown
