"""DM1 of any length laid out as J1939-73 5.7.1 has it, checked byte by byte against hand-worked frames and
against an independent reader (the can-j1939 package's DTC and DM1 parser)."""

import j1939
import pytest
from j1939.diagnostic_messages import DtcLamp

from cranehil.dbc import dm1
from cranehil.dbc.errors import ProtocolError

TIMEOUT = dm1.Dtc(dm1.SPN_COMMAND_TIMEOUT, 9, 2)   # SPN 520192 = 0x7F000
SENSOR = dm1.Dtc(dm1.SPN_SENSOR, 4, 1)             # SPN 520195 = 0x7F003


def test_two_dtcs_are_ten_bytes_lamps_first():
    values = dm1.dm1_values([TIMEOUT, SENSOR], amber=True)
    # amber lamp on (bits 3-4 of byte 1 = 01), flash fields not available (11); then per DTC: SPN bits 0-7,
    # 8-15, bits 16-18 in the top of the FMI's byte, occurrence count
    assert dm1.payload([TIMEOUT, SENSOR], values) == bytes((0b00000100, 0xFF, 0x00, 0xF0, 0xE9, 0x02,
                                                             0x03, 0xF0, 0xE4, 0x01))


def test_an_independent_parser_reads_the_same_dtcs_and_lamps():
    message = dm1.payload([TIMEOUT, SENSOR], dm1.dm1_values([TIMEOUT, SENSOR], amber=True))
    theirs = [j1939.DTC(dtc=int.from_bytes(message[at:at + 4], "little")) for at in (2, 6)]
    assert [(d.spn, d.fmi, d.oc, d.cm) for d in theirs] == [(520192, 9, 2, 0), (520195, 4, 1, 0)]
    reader = j1939.Dm1(ca=None)
    reader._data = list(message)
    reader._parse_dm1_receive_data()
    assert reader.dtc_dic_list == [{"spn": 520192, "fmi": 9, "oc": 2}, {"spn": 520195, "fmi": 4, "oc": 1}]
    lamps = reader.lamp_status
    assert lamps["awl"] == DtcLamp.ON and lamps["pl"] == lamps["rsl"] == lamps["mil"] == DtcLamp.OFF


def test_reading_back_skips_padding_and_the_no_fault_dtc():
    lamps, dtcs = dm1.dtcs_of_payload(bytes((0x04, 0xFF, 0x00, 0xF0, 0xE9, 0x02, 0xFF, 0xFF)))   # a single frame
    assert dtcs == [TIMEOUT] and lamps["AmberWarningLamp"] == 1 and lamps["FlashRedStopLamp"] == 3
    assert dm1.dtcs_of_payload(bytes((0, 0xFF, 0, 0, 0, 0, 0xFF, 0xFF)))[1] == []
    ours = [dm1.Dtc(520192 + i, 31, i + 1) for i in range(20)]
    assert dm1.dtcs_of_payload(dm1.payload(ours, dm1.dm1_values(ours)))[1] == ours
    with pytest.raises(ProtocolError):
        dm1.dtcs_of_payload(bytes(5))
