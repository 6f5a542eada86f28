"""CRC-8 SAE J1850 message checksum and the rolling-counter check.

The checksum byte of a command or parameter message is the CRC-8 (polynomial
0x1D, initial value 0xFF, final XOR 0xFF) over the PGN (or 11-bit id) as three
little-endian bytes followed by every data byte except the checksum byte itself.
Including the PGN means a frame copied onto another valve's PGN fails the check.
`message_checksums` computes it for many frames at once (numpy rows of data).
"""

import numpy as np

from .errors import SequenceError


def _table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


CRC8_TABLE = _table()


def crc8_j1850(data: bytes, crc: int = 0xFF) -> int:
    for byte in data:
        crc = CRC8_TABLE[crc ^ byte]
    return crc ^ 0xFF


def message_checksum(key: int, data: bytes, checksum_byte: int) -> int:
    """Checksum of `data` (the checksum byte is skipped) for the message keyed `key`."""
    return crc8_j1850(key.to_bytes(3, "little") + data[:checksum_byte] + data[checksum_byte + 1 :])


def message_checksums(key: int, data: np.ndarray, length: int, checksum_byte: int) -> np.ndarray:
    """`message_checksum` of every row of `data` (uint8, one frame a row, `length` bytes used)."""
    table = np.array(CRC8_TABLE, np.uint8)
    crc = np.full(len(data), 0xFF, np.uint8)
    for byte in key.to_bytes(3, "little"):
        crc = table[crc ^ np.uint8(byte)]
    for i in range(length):
        if i != checksum_byte:
            crc = table[crc ^ data[:, i]]
    return crc ^ np.uint8(0xFF)


class SequenceChecker:
    """Accepts a rolling counter (modulo `modulus`) that advances by 1..max_step per frame.

    A repeated value means a frozen sender; a larger jump means lost frames.
    The first frame after `reset()` is accepted whatever its value.
    """

    def __init__(self, message: str, modulus: int = 16, max_step: int = 2):
        self.message = message
        self.modulus = modulus
        self.max_step = max_step
        self.previous: int | None = None

    def reset(self) -> None:
        self.previous = None

    def check(self, counter: int) -> None:
        previous, self.previous = self.previous, counter
        if previous is None:
            return
        step = (counter - previous) % self.modulus
        if not 1 <= step <= self.max_step:
            raise SequenceError(self.message, previous, counter)
