"""DM1 (active diagnostic trouble codes) contents and the project's suspect parameter numbers.

A DTC is an SPN (19 bits, split over two DBC signals), an FMI (the DBC's
table, `vocabulary.Fmi`) and an occurrence count. The single-frame DM1 carries
the lamp status and the first active DTC; with no fault active the DTC fields
are zero (J1939-73). The SPNs below are in the manufacturer-specific range
520192..524287.
"""

from __future__ import annotations

from dataclasses import dataclass

SPN_COMMAND_TIMEOUT = 520192      # remote command time-out (FMI 9, AbnormalUpdateRate)
SPN_SPOOL_MONITOR = 520193        # spool position away from its reference (FMI 7, MechanicalNotResponding)
SPN_COMMAND_SEQUENCE = 520194     # bad counter or checksum on a command (FMI 19, NetworkDataError)
SPN_SENSOR = 520195               # sensor stale or out of range (FMI 9 stale, FMI 2 Erratic)
SPN_PARAMETERS = 520196           # stored parameter set invalid (FMI 13, OutOfCalibration)
SPN_OPERATOR_INPUT = 520197       # operator input lost or invalid (FMI 9)
SPN_VALVE = 520198                # a valve reports a fault (FMI 31, ConditionExists)
SPN_HYDRAULIC = 520199            # pressure lost at a cylinder port: a burst hose (FMI 1, BelowNormal)
SPN_FOREIGN_SENDER = 520200       # frames of a PGN it takes from another sender, ignored (FMI 19, NetworkDataError)

LAMP_OFF, LAMP_ON = 0, 1


@dataclass(frozen=True)
class Dtc:
    spn: int
    fmi: int
    occurrences: int = 1


def dm1_values(dtcs: list[Dtc], *, amber: bool = False, red: bool = False) -> dict[str, int]:
    """DM1 signal values for the active DTCs (the first one goes in the frame)."""
    first = dtcs[0] if dtcs else Dtc(0, 0, 0)
    return {
        "ProtectLamp": LAMP_OFF, "AmberWarningLamp": LAMP_ON if amber else LAMP_OFF,
        "RedStopLamp": LAMP_ON if red else LAMP_OFF, "MalfunctionLamp": LAMP_OFF,
        "FlashProtectLamp": 3, "FlashAmberWarningLamp": 3, "FlashRedStopLamp": 3, "FlashMalfunctionLamp": 3,
        "SPN_Low": first.spn & 0xFFFF, "SPN_High": (first.spn >> 16) & 0x7, "FMI": first.fmi,
        "OccurrenceCount": min(first.occurrences, 126), "SPNConversionMethod": 0,
    }


def dtc_of(values: dict[str, float]) -> Dtc | None:
    """The DTC a decoded DM1 carries, None when no fault is active."""
    spn = int(values["SPN_Low"]) | int(values["SPN_High"]) << 16
    if spn == 0:
        return None
    return Dtc(spn, int(values["FMI"]), int(values["OccurrenceCount"]))
