"""SAE J1939-21 identifier arithmetic: priority, PGN, destination and source address.

A 29-bit identifier is priority (3) | EDP (1) | DP (1) | PF (8) | PS (8) | SA (8).
For PDU1 formats (PF < 240) PS is a destination address and not part of the PGN;
for PDU2 (PF >= 240) PS is the group extension. `pgn_of` and `source_of` take an
identifier or a numpy array of them (the columnar log reader's whole chunks).
"""

import numpy as np

GLOBAL_ADDRESS = 0xFF
NULL_ADDRESS = 0xFE
PDU2_THRESHOLD = 240


def is_pdu1(pgn: int) -> bool:
    return ((pgn >> 8) & 0xFF) < PDU2_THRESHOLD


def pgn_of(arbitration_id: int) -> int:
    """The PGN of a 29-bit identifier, with the destination address cleared for PDU1."""
    pgn = (arbitration_id >> 8) & 0x3FFFF
    if is_pdu1(pgn):
        pgn &= 0x3FF00
    return pgn


def pgns_of(arbitration_ids: np.ndarray) -> np.ndarray:
    """`pgn_of` for an array of 29-bit identifiers."""
    pgn = (arbitration_ids >> 8) & 0x3FFFF
    return np.where(((pgn >> 8) & 0xFF) < PDU2_THRESHOLD, pgn & 0x3FF00, pgn)


def source_of(arbitration_id: int) -> int:
    return arbitration_id & 0xFF


def destination_of(arbitration_id: int) -> int | None:
    """Destination address of a PDU1 frame, None for broadcast PDU2 frames."""
    pgn = (arbitration_id >> 8) & 0x3FFFF
    return pgn & 0xFF if is_pdu1(pgn) else None


def priority_of(arbitration_id: int) -> int:
    return (arbitration_id >> 26) & 0x7


def make_id(priority: int, pgn: int, source: int, destination: int = GLOBAL_ADDRESS) -> int:
    """Build a 29-bit identifier; `destination` is used only for PDU1 PGNs."""
    if not 0 <= priority <= 7:
        raise ValueError(f"J1939 priority {priority} outside 0..7")
    if not 0 <= source <= 0xFF or not 0 <= destination <= 0xFF:
        raise ValueError(f"J1939 address out of range: source {source}, destination {destination}")
    if is_pdu1(pgn):
        pgn = (pgn & 0x3FF00) | destination
    return (priority << 26) | (pgn << 8) | source
