"""The codec: round trips over every message (hypothesis), agreement with cantools, and each bad-input error."""

import math
import struct

import cantools
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cranehil.dbc import MACHINE_DBC, RIG_DBC, j1939
from cranehil.dbc.checksum import message_checksum
from cranehil.dbc.codec import machine_codec, rig_codec
from cranehil.dbc.errors import (
    ChecksumError,
    EncodeError,
    FrameLengthError,
    SignalRangeError,
    UnknownFrameError,
    UnknownMessageError,
)

MACHINE = machine_codec()
RIG = rig_codec()
CANTOOLS = {"machine": cantools.database.load_file(str(MACHINE_DBC)), "rig": cantools.database.load_file(str(RIG_DBC))}
ALL = [("machine", n) for n in MACHINE.messages] + [("rig", n) for n in RIG.messages]
CODECS = {"machine": MACHINE, "rig": RIG}


def _raw_bounds(s):
    if s.is_float:
        return None
    lo = max(s.raw_min, math.ceil((s.minimum - s.offset) / s.scale - 1e-9))
    hi = min(s.raw_max, math.floor((s.maximum - s.offset) / s.scale + 1e-9))
    return lo, hi


def signal_value(s):
    if s.is_float:
        as32 = st.floats(s.minimum, s.maximum).map(lambda v: struct.unpack("<f", struct.pack("<f", v))[0])
        return as32.filter(lambda v: s.minimum <= v <= s.maximum)
    lo, hi = _raw_bounds(s)
    raw = st.one_of(st.sampled_from([lo, hi]), st.integers(lo, hi))
    return raw.map(lambda r: r * s.scale + s.offset if (s.scale != 1 or s.offset != 0) else r)


@st.composite
def message_values(draw, spec):
    values = {}
    mux = None
    if spec.multiplexer is not None:
        mux = draw(st.sampled_from(sorted(spec.mux_values)))
        values[spec.multiplexer.name] = mux
    for s in spec.signals:
        if s.is_multiplexer or s.name == "Checksum" or (s.mux_ids is not None and mux not in s.mux_ids):
            continue
        values[s.name] = draw(signal_value(s))
    return values


@pytest.mark.parametrize(("bus", "name"), ALL, ids=[f"{b}.{n}" for b, n in ALL])
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_round_trip_and_cantools_agree(bus, name, data):
    codec = CODECS[bus]
    spec = codec.message(name)
    values = data.draw(message_values(spec))
    payload = codec.encode(name, values)
    assert len(payload) == spec.length
    source = data.draw(st.integers(0, 0xFD)) if spec.is_extended else None
    arb = codec.arbitration_id(spec, source)
    decoded = codec.decode(arb, payload, spec.is_extended)
    assert decoded.name == name
    if spec.is_extended:
        assert decoded.source == source
    for key, value in values.items():
        s = spec.by_name[key]
        tol = 1e-6 * max(1.0, abs(value)) if s.is_float else abs(s.scale) * 0.5 + 1e-9
        assert abs(decoded.values[key] - value) <= tol, key
    # cantools, an independent decoder, reads the same values from the DBC's own frame id.
    reference = CANTOOLS[bus].decode_message(spec.frame_id, payload, decode_choices=False)
    for key, value in decoded.values.items():
        assert reference[key] == pytest.approx(value, rel=1e-6, abs=1e-9), key


def test_pgn_match_ignores_priority_source_and_destination():
    spec = MACHINE.message("AuxValveCommand_2")
    values = {"PortFlowCommand": 10, "ValveState": 1, "FailSafeMode": 0, "PortFlowCommandExt": 10, "Counter": 1}
    payload = MACHINE.encode(spec.name, values)
    other = j1939.make_id(6, spec.key, 0x42)
    assert MACHINE.decode(other, payload, True).source == 0x42
    claim = MACHINE.message("AddressClaimed")
    to_node = j1939.make_id(6, claim.key, 0x81, destination=0x20)
    decoded = MACHINE.decode(to_node, bytes(8), True)
    assert (decoded.name, decoded.source, decoded.destination) == ("AddressClaimed", 0x81, 0x20)


def test_unused_bits_are_sent_as_ones():
    payload = MACHINE.encode("ShoulderAngle", {"ShoulderAngle": 0.0, "SensorStatus": 0, "Counter": 0})
    assert payload[2] == 0b00001100  # status (bits 0-1) and counter (4-7) zero, bits 2-3 unused


def test_unknown_identifier():
    with pytest.raises(UnknownFrameError, match="0x18FF9F00"):
        MACHINE.decode(0x18FF9F00, bytes(8), True)
    with pytest.raises(UnknownFrameError, match="0x7FF"):
        RIG.decode(0x7FF, bytes(8), False)
    with pytest.raises(UnknownMessageError, match="NoSuchMessage"):
        MACHINE.encode("NoSuchMessage", {})


def test_wrong_length_names_message():
    arb = MACHINE.arbitration_id(MACHINE.message("ShoulderAngle"))
    with pytest.raises(FrameLengthError, match="ShoulderAngle: frame has 8 data bytes, DBC says 3"):
        MACHINE.decode(arb, bytes(8), True)


def test_out_of_range_on_encode_and_decode_names_signal():
    with pytest.raises(SignalRangeError, match=r"OperatorCommand.ToolVelocityX = 1.5 outside \[-1.0, 1.0\]"):
        MACHINE.encode("OperatorCommand", {"ToolVelocityX": 1.5, "ToolVelocityY": 0, "SlewRate": 0,
                                           "ShoulderThumbwheel": 0, "Mode": 0, "DeadMan": 0, "Counter": 0})
    spec = MACHINE.message("AuxValveCommand_0")
    data = bytearray(MACHINE.encode(spec.name, {"PortFlowCommand": 0, "ValveState": 0, "FailSafeMode": 0,
                                                "PortFlowCommandExt": 0, "Counter": 0}))
    data[0] = 0xFF  # 102 % > 100 %, with a valid checksum
    data[7] = message_checksum(spec.key, bytes(data), 7)
    with pytest.raises(SignalRangeError, match=r"AuxValveCommand_0\.PortFlowCommand = 102"):
        MACHINE.decode(MACHINE.arbitration_id(spec), bytes(data), True)
    with pytest.raises(SignalRangeError, match="ParamId"):
        MACHINE.encode("ParamRequest_0", {"Command": 0, "Counter": 0, "ParamId": 200})


def test_checksum_error_and_missing_or_unknown_signals():
    values = {"PortFlowCommand": 10, "ValveState": 1, "FailSafeMode": 0, "PortFlowCommandExt": 10, "Counter": 1}
    payload = bytearray(MACHINE.encode("AuxValveCommand_1", values))
    payload[0] ^= 0x01
    arb = MACHINE.arbitration_id(MACHINE.message("AuxValveCommand_1"))
    with pytest.raises(ChecksumError, match="AuxValveCommand_1: checksum"):
        MACHINE.decode(arb, bytes(payload), True)
    with pytest.raises(EncodeError, match="signal Counter missing"):
        MACHINE.encode("AuxValveCommand_1", {k: v for k, v in values.items() if k != "Counter"})
    with pytest.raises(EncodeError, match="no signal named 'Flow'"):
        MACHINE.encode("AuxValveCommand_1", {**values, "Flow": 1})


def test_frame_copied_to_another_valve_fails_its_checksum():
    values = {"PortFlowCommand": 10, "ValveState": 1, "FailSafeMode": 0, "PortFlowCommandExt": 10, "Counter": 1}
    payload = MACHINE.encode("AuxValveCommand_1", values)
    with pytest.raises(ChecksumError):
        MACHINE.decode(MACHINE.arbitration_id(MACHINE.message("AuxValveCommand_2")), payload, True)


def _upper_values(spec) -> dict[str, float]:
    """Each signal at the top of its range (the first multiplexed page)."""
    mux = min(spec.mux_values) if spec.multiplexer is not None else None
    values = {} if mux is None else {spec.multiplexer.name: mux}
    for s in spec.signals:
        if s.is_multiplexer or s.name == "Checksum" or (s.mux_ids is not None and mux not in s.mux_ids):
            continue
        values[s.name] = s.maximum if s.is_float else _raw_bounds(s)[1] * s.scale + s.offset
    return values


def test_codecs_built_all_at_once_still_agree_with_cantools():
    """`compile_all` (what a real-time run does first) puts the same encoders and decoders in place as a first
    use does: every message of both buses, each signal at the top of its range, read back by cantools."""
    for bus, codec in {"machine": machine_codec(), "rig": rig_codec()}.items():
        codec.compile_all()
        for name, spec in codec.messages.items():
            assert not hasattr(spec.encoder, "compile_now") and not hasattr(spec.decoder, "compile_now"), name
            values = _upper_values(spec)
            payload = codec.encode(name, values)
            reference = CANTOOLS[bus].decode_message(spec.frame_id, payload, decode_choices=False)
            decoded = codec.decode(spec.frame_id, payload, spec.is_extended).values
            for key, value in values.items():
                assert reference[key] == pytest.approx(value, rel=1e-6, abs=1e-9) == decoded[key], (name, key)
