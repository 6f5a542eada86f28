"""CRC-8 SAE J1850 and the rolling-counter check."""

import pytest

from cranehil.dbc.checksum import SequenceChecker, crc8_j1850, message_checksum
from cranehil.dbc.errors import SequenceError


def test_crc8_j1850_check_value():
    # The catalogue check value of CRC-8/SAE-J1850 for "123456789".
    assert crc8_j1850(b"123456789") == 0x4B


def test_message_checksum_depends_on_pgn_and_skips_its_own_byte():
    data = bytes([1, 2, 3, 4, 5, 6, 7, 0])
    a = message_checksum(0xFE31, data, 7)
    assert a == message_checksum(0xFE31, data[:7] + b"\xaa", 7)
    assert a != message_checksum(0xFE32, data, 7)


def test_sequence_accepts_increments_and_wraps():
    checker = SequenceChecker("m")
    for c in [14, 15, 0, 1, 3]:
        checker.check(c)


@pytest.mark.parametrize("bad", [5, 9])
def test_sequence_rejects_repeat_and_jump(bad):
    checker = SequenceChecker("m")
    checker.check(5)
    with pytest.raises(SequenceError, match="5 -> "):
        checker.check(bad)
