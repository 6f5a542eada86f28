"""Node base: cyclic sends at DBC cycle times, subscriptions with staleness, bad frames survived."""

import can

from cranehil.dbc import j1939
from cranehil.runtime.node import Node

from .helpers import CODECS, private_ports


class Sensor(Node):
    period_s = 0.01

    def __init__(self):
        super().__init__("ShoulderSensor", CODECS, CODECS["machine"].node_addresses["ShoulderSensor"])
        self.angle = 0.25
        self.every("machine", "ShoulderAngle", lambda now: {"ShoulderAngle": self.angle, "SensorStatus": 0})


class Listener(Node):
    def __init__(self):
        super().__init__("Controller", CODECS, 0x20)
        self.seen = []
        self.angle = self.subscribe("machine", "ShoulderAngle", handler=lambda d, now: self.seen.append(d))
        self.cmd = self.subscribe("machine", "OperatorCommand", check_sequence=True)


def wired():
    ports = private_ports()
    sensor, listener = Sensor(), Listener()
    sensor.attach(ports)
    listener.attach(ports)
    return ports, sensor, listener


def run(nodes, t0, t1, dt=0.01):
    steps = round((t1 - t0) / dt)
    for k in range(steps + 1):
        for n in nodes:
            n.drain("machine")
            n.tick(t0 + k * dt)


def test_cyclic_rate_follows_dbc_and_counter_advances():
    _ports, sensor, listener = wired()
    run([sensor, listener], 0.0, 0.99)
    assert listener.angle.count == 50  # 20 ms cycle over 1 s
    counters = [d.values["Counter"] for d in listener.seen]
    assert counters[:17] == [*range(16), 0]
    assert listener.seen[-1].source == 0xA1
    assert abs(listener.angle.values["ShoulderAngle"] - 0.25) < 1e-4


def test_staleness_after_three_cycles():
    _ports, sensor, listener = wired()
    run([sensor, listener], 0.0, 0.1)
    assert not listener.angle.is_stale(0.1)
    run([listener], 0.11, 0.2)
    assert listener.angle.is_stale(0.2)  # last frame at 0.1 s, stale after 3 x 20 ms


def test_malformed_unknown_and_out_of_sequence_frames_are_counted_not_raised():
    ports, _sensor, listener = wired()
    bus = ports["machine"]
    angle = CODECS["machine"].message("ShoulderAngle")
    arb = j1939.make_id(3, angle.key, 0xA1)
    bus.send(can.Message(arbitration_id=arb, data=b"\x00" * 8, is_extended_id=True))  # wrong length
    bus.send(can.Message(arbitration_id=0x18FF9E55, data=b"\x00" * 8, is_extended_id=True))  # unknown id
    bus.send(can.Message(arbitration_id=0x123, data=b"", is_extended_id=False))  # standard id on a J1939 bus
    op = CODECS["machine"]
    values = {"ToolVelocityX": 0, "ToolVelocityY": 0, "SlewRate": 0, "ShoulderThumbwheel": 0, "Mode": 2, "DeadMan": 1}
    for counter in (3, 4, 4):  # the repeat is a frozen sender
        data = op.encode("OperatorCommand", {**values, "Counter": counter})
        bus.send(can.Message(arbitration_id=op.arbitration_id(op.message("OperatorCommand"), 0x28), data=data,
                             is_extended_id=True))
    listener.drain("machine")
    assert listener.errors[("FrameLengthError", "ShoulderAngle")] == 1
    assert listener.errors[("SequenceError", "OperatorCommand")] == 1
    assert listener.cmd.count == 2 and listener.cmd.rejected == 1
    assert listener.angle.count == 0


def test_a_node_that_overrides_send_frame_gets_every_frame_it_sends():
    """`send` (and so every cyclic message) goes through an overridden `send_frame`: the rig's observer, which
    must never send, relies on it."""
    class Quiet(Sensor):
        def __init__(self):
            super().__init__()
            self.held = []

        def send_frame(self, bus, msg):
            self.held.append(msg.arbitration_id)
            return True

    ports = private_ports()
    quiet, listener = Quiet(), Listener()
    quiet.attach(ports)
    listener.attach(ports)
    run([quiet, listener], 0.0, 0.1)
    assert len(quiet.held) == 6 and not listener.seen and quiet.sent["machine"] == 0   # 20 ms over 0.1 s
