"""Bus ports: every local inbox but the sender's gets a frame; with routing on, only the inboxes that hear it."""

import can

from cranehil.runtime import port as port_module
from cranehil.runtime.node import Node

from .helpers import CODECS, private_ports


class Hearing(Node):
    def __init__(self, name, *messages):
        super().__init__(name, CODECS, 0x30)
        for m in messages:
            self.subscribe("machine", m)


def _angle_frame(source):
    return CODECS["machine"].encode_frame("ShoulderAngle", {"ShoulderAngle": 0.1, "SensorStatus": 0, "Counter": 0},
                                          source=source)


def _wired():
    ports = private_ports()
    nodes = Hearing("a", "ShoulderAngle"), Hearing("b", "ElbowAngle"), Hearing("c")
    for n in nodes:
        n.attach(ports)
    return ports["machine"], nodes


def test_without_routing_every_other_inbox_gets_the_frame():
    machine, (a, b, c) = _wired()
    machine.send(_angle_frame(0xA1), origin=c.inboxes["machine"])
    assert [len(n.inboxes["machine"]) for n in (a, b, c)] == [1, 1, 0]


def test_with_routing_only_the_nodes_that_subscribe_get_it_from_any_source_address():
    machine, (a, b, c) = _wired()
    machine.set_routing(True)
    for source in (0xA1, 0xA2):
        machine.send(_angle_frame(source))
    machine.send(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b""))   # nobody's
    assert [len(n.inboxes["machine"]) for n in (a, b, c)] == [2, 0, 0]
    a.drain("machine")
    assert a.subscription("machine", "ShoulderAngle").count == 2
    machine.set_routing(False)
    machine.send(_angle_frame(0xA1))
    assert [len(n.inboxes["machine"]) for n in (a, b, c)] == [1, 1, 1]


def test_routes_of_a_bus_full_of_random_identifiers_stay_bounded(monkeypatch):
    monkeypatch.setattr(port_module, "MAX_ROUTES", 8)
    machine, (a, _, _) = _wired()
    machine.set_routing(True)
    for i in range(100):
        machine.send(can.Message(arbitration_id=0x1000 + i, is_extended_id=True, data=b""))
    machine.send(_angle_frame(0xA1))
    assert len(machine._routes) <= 8
    assert len(a.inboxes["machine"]) == 1
