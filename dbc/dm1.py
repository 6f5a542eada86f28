"""DM1 (active diagnostic trouble codes) contents and the project's suspect parameter numbers.

A DTC is an SPN (19 bits, split over two DBC signals), an FMI (the DBC's
table, `vocabulary.Fmi`) and an occurrence count. The DM1 message is two
bytes of lamp status and four bytes per active DTC (J1939-73 5.7.1): with
none or one active it fits a single frame (the DBC's `DM1`, the DTC fields
zero when none is active); with more it goes as one multi-packet message by
the transport protocol's BAM (`dbc/transport.py`), whose payload `payload`
builds and `dtcs_of_payload` reads. The SPNs below are in the
manufacturer-specific range 520192..524287, but for the network's own
(SPN 639, J1939 network #1), which every J1939 ECU reports the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ProtocolError

SPN_COMMAND_TIMEOUT = 520192      # remote command time-out (FMI 9, AbnormalUpdateRate)
SPN_SPOOL_MONITOR = 520193        # spool position away from its reference (FMI 7, MechanicalNotResponding)
SPN_COMMAND_SEQUENCE = 520194     # bad counter or checksum on a command (FMI 19, NetworkDataError)
SPN_SENSOR = 520195               # sensor stale or out of range (FMI 9 stale, FMI 2 Erratic)
SPN_PARAMETERS = 520196           # stored parameter set invalid (FMI 13, OutOfCalibration)
SPN_OPERATOR_INPUT = 520197       # operator input lost or invalid (FMI 9)
SPN_VALVE = 520198                # a valve reports a fault (FMI 31, ConditionExists)
SPN_HYDRAULIC = 520199            # pressure lost at a cylinder port: a burst hose (FMI 1, BelowNormal)
SPN_FOREIGN_SENDER = 520200       # frames of a PGN it takes from another sender, ignored (FMI 19, NetworkDataError)
SPN_NETWORK = 639                 # J1939 network #1, its own interface: frames it could not send (FMI 9,
                                  # AbnormalUpdateRate: a full transmit queue), bus-off (FMI 14, SpecialInstructions)

LAMP_OFF, LAMP_ON = 0, 1
LAMP_NOT_AVAILABLE = 3   # a flash field a node does not use
PGN_DM1 = 0xFECA
SINGLE_FRAME_DTCS = 1    # more than this many active DTCs: BAM
LAMP_SIGNALS = ("ProtectLamp", "AmberWarningLamp", "RedStopLamp", "MalfunctionLamp")   # 2 bits each, from bit 0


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
        "FlashProtectLamp": LAMP_NOT_AVAILABLE, "FlashAmberWarningLamp": LAMP_NOT_AVAILABLE,
        "FlashRedStopLamp": LAMP_NOT_AVAILABLE, "FlashMalfunctionLamp": LAMP_NOT_AVAILABLE,
        "SPN_Low": first.spn & 0xFFFF, "SPN_High": (first.spn >> 16) & 0x7, "FMI": first.fmi,
        "OccurrenceCount": min(first.occurrences, 126), "SPNConversionMethod": 0,
    }


def payload(dtcs: list[Dtc], values: dict[str, int]) -> bytes:
    """The DM1 message of any length: the lamp bytes of `values` (`dm1_values`), then 4 bytes per DTC: SPN
    bits 0-7, 8-15, bits 16-18 over the FMI, conversion method over the occurrence count."""
    lamps = sum(int(values[name]) << 2 * i for i, name in enumerate(LAMP_SIGNALS))
    flash = sum(int(values["Flash" + name]) << 2 * i for i, name in enumerate(LAMP_SIGNALS))
    out = bytearray((lamps, flash))
    for d in dtcs:
        out += bytes((d.spn & 0xFF, d.spn >> 8 & 0xFF, (d.spn >> 16 & 0x7) << 5 | d.fmi & 0x1F,
                      min(d.occurrences, 126) & 0x7F))
    return bytes(out)


def dtcs_of_payload(data: bytes) -> tuple[dict[str, int], list[Dtc]]:
    """The lamps and the active DTCs of a DM1 message of any length (a single frame's 8 bytes too): padding
    (0xFF) and the all-zero "no fault" DTC are not faults. `ProtocolError` for fewer than 6 bytes."""
    if len(data) < 6:
        raise ProtocolError(f"DM1: {len(data)} bytes, at least 6 (lamps and one DTC)")
    lamps = {name: data[0] >> 2 * i & 0x3 for i, name in enumerate(LAMP_SIGNALS)}
    lamps |= {"Flash" + name: data[1] >> 2 * i & 0x3 for i, name in enumerate(LAMP_SIGNALS)}
    dtcs = []
    for at in range(2, len(data) - 3, 4):
        raw = data[at:at + 4]
        spn = raw[0] | raw[1] << 8 | (raw[2] >> 5) << 16
        if raw == b"\xff\xff\xff\xff" or spn == 0:
            continue
        dtcs.append(Dtc(spn, raw[2] & 0x1F, raw[3] & 0x7F))
    return lamps, dtcs


def dtc_of(values: dict[str, float]) -> Dtc | None:
    """The DTC a decoded DM1 carries, None when no fault is active."""
    spn = int(values["SPN_Low"]) | int(values["SPN_High"]) << 16
    if spn == 0:
        return None
    return Dtc(spn, int(values["FMI"]), int(values["OccurrenceCount"]))
