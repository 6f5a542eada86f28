"""Bus names the python-can way, and clear errors for bad ones."""

import can
import pytest

from cranehil.runtime.busspec import BusSpecError, open_bus, parse_bus_spec


def test_parse_forms():
    assert parse_bus_spec("virtual", "machine").channel == "machine"
    assert parse_bus_spec("virtual:abc").channel == "abc"
    spec = parse_bus_spec("socketcan:vcan0")
    assert (spec.interface, spec.channel) == ("socketcan", "vcan0")
    spec = parse_bus_spec("slcan:/dev/ttyACM0@250000")
    assert (spec.interface, spec.channel, spec.bitrate) == ("slcan", "/dev/ttyACM0", 250000)
    assert parse_bus_spec(None).interface is None
    assert parse_bus_spec("default").interface is None


@pytest.mark.parametrize(("text", "message"), [
    ("nosuchbus:x", "unknown python-can interface 'nosuchbus'"),
    ("socketcan", "socketcan needs a channel"),
    ("slcan:/dev/x@fast", "bitrate 'fast' is not an integer"),
    (":vcan0", "missing interface"),
])
def test_bad_names(text, message):
    with pytest.raises(BusSpecError, match=message):
        parse_bus_spec(text)


def test_open_virtual_bus_carries_frames_between_connections():
    a = open_bus(parse_bus_spec("virtual:test-open"))
    b = open_bus(parse_bus_spec("virtual:test-open"))
    try:
        a.send(can.Message(arbitration_id=0x123, data=b"\x01\x02", is_extended_id=False))
        msg = b.recv(1.0)
        assert msg is not None and msg.arbitration_id == 0x123 and bytes(msg.data) == b"\x01\x02"
    finally:
        a.shutdown()
        b.shutdown()


def test_open_error_names_the_bus():
    with pytest.raises(BusSpecError, match="cannot open bus slcan:/nonexistent/tty"):
        open_bus(parse_bus_spec("slcan:/nonexistent/tty"))
