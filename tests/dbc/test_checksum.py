"""CRC-8 SAE J1850 (frame by frame and for many frames), the J1939 PGN of many identifiers, the rolling-counter
check."""

import numpy as np
import pytest

from cranehil.dbc.checksum import SequenceChecker, crc8_j1850, message_checksum, message_checksums
from cranehil.dbc.errors import SequenceError
from cranehil.dbc.j1939 import pgn_of, pgns_of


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


def test_checksums_of_many_frames_are_each_frames_checksum():
    rng = np.random.default_rng(7)
    data = rng.integers(0, 256, (500, 8), dtype=np.uint8)
    got = message_checksums(0xFE00, data, 8, 7)
    assert list(got) == [message_checksum(0xFE00, bytes(row), 7) for row in data]
    assert len(set(got.tolist())) > 100   # not a constant


def test_pgns_of_many_identifiers_clear_the_pdu1_destination():
    ids = np.array([0x18FECA80, 0x0CFE2080, 0x0C302080, 0x0C3020FF, 0x18EA00FE], np.int64)
    assert pgns_of(ids).tolist() == [0xFECA, 0xFE20, 0x3000, 0x3000, 0xEA00]
    assert pgns_of(ids).tolist() == [pgn_of(int(i)) for i in ids]


def test_crc8_j1850_agrees_with_a_crc_library_cranehil_did_not_write():
    from crc import Calculator, Crc8
    stock = Calculator(Crc8.SAEJ1850)
    rng = np.random.default_rng(7)
    frames = [b"", b"\x00", bytes(range(256)), *(rng.integers(0, 256, 10, dtype=np.uint8).tobytes() for _ in range(50))]
    assert [crc8_j1850(f) for f in frames] == [stock.checksum(f) for f in frames]
