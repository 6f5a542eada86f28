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


def test_a_virtual_bus_alone_on_its_channel_hands_frames_to_python_can_once_a_listener_joins(monkeypatch):
    """Alone on its channel, python-can would deliver a node's frame to nobody, so it is not handed one; another bus
    instance that joins the channel gets every frame from then on, as a `can.Message` with the node's identifier,
    bytes and time."""
    ports = private_ports()
    machine = ports["machine"]
    sender, hearer = Node("s", CODECS, 0xA1), Hearing("a", "ShoulderAngle")
    for n in (sender, hearer):
        n.attach(ports)
    handed: list[can.Message] = []
    send = machine.bus.send
    monkeypatch.setattr(machine.bus, "send", lambda msg, timeout=None: (handed.append(msg), send(msg, timeout)))
    values = {"ShoulderAngle": 0.1, "SensorStatus": 0}
    assert sender.send("machine", "ShoulderAngle", values) and handed == []
    listener = can.Bus(interface="virtual", channel=machine.bus.channel_id)
    try:
        sender.now = 2.5
        assert sender.send("machine", "ShoulderAngle", {**values, "ShoulderAngle": 0.2}) and len(handed) == 1
        got = listener.recv(1.0)
        assert isinstance(got, can.Message) and got.timestamp == 2.5
        assert (got.arbitration_id, got.is_extended_id) == (_angle_frame(0xA1).arbitration_id, True)
        assert CODECS["machine"].decode(got.arbitration_id, bytes(got.data), True).values["ShoulderAngle"] == 0.2
        assert listener.recv(0.0) is None
    finally:
        listener.shutdown()
    assert sender.send("machine", "ShoulderAngle", values) and len(handed) == 1
    assert (machine.frames_sent, machine.tx_errors, len(hearer.inboxes["machine"])) == (3, 0, 3)
    hearer.drain("machine")
    assert hearer.subscription("machine", "ShoulderAngle").values["ShoulderAngle"] == 0.1


def test_a_closed_virtual_bus_refuses_frames_even_where_another_bus_is_on_its_channel():
    ports = private_ports()
    machine = ports["machine"]
    other = can.Bus(interface="virtual", channel=machine.bus.channel_id)
    try:
        machine.bus.shutdown()
        assert not machine.send(_angle_frame(0xA1)) and machine.tx_errors == 1 and other.recv(0.0) is None
    finally:
        other.shutdown()


def test_a_virtual_bus_alone_on_its_channel_is_polled_only_for_what_others_left_in_its_queue(monkeypatch):
    """Alone on its channel nothing can arrive but what another instance put there before it left: python-can is
    not asked while the queue is empty; a frame left behind, and one from an instance still on the channel, are
    pumped into the inbox."""
    ports = private_ports()
    machine = ports["machine"]
    hearer = Hearing("a", "ShoulderAngle")
    hearer.attach(ports)
    polls = []
    recv = machine.bus.recv
    monkeypatch.setattr(machine.bus, "recv", lambda timeout=None: (polls.append(timeout), recv(timeout))[1])
    assert machine.pump() == 0 and polls == []
    other = can.Bus(interface="virtual", channel=machine.bus.channel_id)
    other.send(_angle_frame(0xA1))
    other.shutdown()
    assert machine.pump() == 1 and len(polls) == 2   # the frame, then the empty queue's answer
    other = can.Bus(interface="virtual", channel=machine.bus.channel_id)
    try:
        assert machine.pump() == 0 and len(polls) == 3   # someone on the channel: asked
        other.send(_angle_frame(0xA2))
        assert machine.pump() == 1
    finally:
        other.shutdown()
    hearer.drain("machine")
    assert hearer.subscription("machine", "ShoulderAngle").count == 2
