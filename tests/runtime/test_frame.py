"""A node's frame reads like the `can.Message` python-can would deliver for it, and becomes one for python-can."""

import can

from cranehil.runtime.frame import Frame


def test_a_frame_becomes_the_can_message_python_can_sends():
    for ident, extended, data in ((0x18FF2AA1, True, b"\x01\x02\x03\x04\x05\x06\x07\x08"), (0x123, False, b"\xff")):
        frame = Frame(1.25, ident, extended, data)
        msg = frame.to_message()
        assert isinstance(msg, can.Message) and msg.equals(can.Message(timestamp=1.25, arbitration_id=ident,
                                                                         is_extended_id=extended, data=data))
        assert (frame.dlc, msg.dlc) == (len(data), len(data))
        assert not (frame.is_error_frame or frame.is_remote_frame or frame.is_fd)
    assert "0x123" in repr(Frame(0.0, 0x123, False, b"\xff"))
