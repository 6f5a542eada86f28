"""Both DBC files: strict cantools load, an independent parser (canmatrix), layout and J1939 rules."""

import canmatrix.formats
import cantools
import pytest

from cranehil.dbc import MACHINE_DBC, RIG_DBC, j1939
from cranehil.dbc.codec import machine_codec, rig_codec

DBCS = [MACHINE_DBC, RIG_DBC]
ISO_VALVE_PGNS = {0xFE30: "AuxValveCommand", 0xFE10: "AuxValveEstimatedFlow", 0xFE20: "AuxValveMeasuredFlow"}


@pytest.mark.parametrize("path", DBCS, ids=lambda p: p.name)
def test_strict_cantools_load(path):
    db = cantools.database.load_file(str(path), strict=True)
    assert len(db.messages) >= 20


@pytest.mark.parametrize("path", DBCS, ids=lambda p: p.name)
def test_canmatrix_reads_the_same_messages(path):
    matrices = canmatrix.formats.loadp(str(path))
    frames = {f.name: f for m in matrices.values() for f in m.frames}
    db = cantools.database.load_file(str(path))
    assert set(frames) == {m.name for m in db.messages}
    for msg in db.messages:
        frame = frames[msg.name]
        assert frame.size == msg.length
        assert {s.name for s in frame.signals} == {s.name for s in msg.signals}
        assert frame.arbitration_id.id == msg.frame_id


@pytest.mark.parametrize("codec_factory", [machine_codec, rig_codec], ids=["machine", "rig"])
def test_no_overlapping_signals_per_multiplexer_value(codec_factory):
    codec = codec_factory()
    for spec in codec.messages.values():
        variants = sorted(spec.mux_values) or [None]
        for mux in variants:
            used = 0
            for s in spec.signals:
                if s.mux_ids is not None and mux not in s.mux_ids:
                    continue
                bits = s.mask << s.start
                assert not used & bits, f"{spec.name}: {s.name} overlaps (mux {mux})"
                assert s.start + s.length <= 8 * spec.length, f"{spec.name}: {s.name} beyond the frame"
                used |= bits


@pytest.mark.parametrize("codec_factory", [machine_codec, rig_codec], ids=["machine", "rig"])
def test_every_message_has_sender_send_type_units_and_ranges(codec_factory):
    codec = codec_factory()
    nodes = {n.name for n in codec.database.nodes}
    for spec in codec.messages.values():
        assert spec.senders and set(spec.senders) <= nodes, spec.name
        assert spec.send_type in ("Cyclic", "Spontaneous"), spec.name
        if spec.send_type == "Cyclic":
            assert spec.cycle_time_s and spec.cycle_time_s > 0, spec.name
        assert spec.comment, spec.name
        for s in spec.signals:
            assert s.minimum < s.maximum or s.length == 1, f"{spec.name}.{s.name}"
            assert s.comment, f"{spec.name}.{s.name}"


def test_machine_bus_is_j1939_with_valid_pgns():
    codec = machine_codec()
    assert codec.bitrate == 250_000
    for spec in codec.messages.values():
        assert spec.is_extended, spec.name
        pgn = spec.key
        base = pgn & 0x3FFF0 if (pgn & 0xFFF0) in ISO_VALVE_PGNS else None
        if base is not None:
            assert spec.name.startswith(ISO_VALVE_PGNS[base]), spec.name
            assert spec.name.endswith(f"_{pgn - base}")
        elif spec.name == "DM1":
            assert pgn == 0xFECA
        elif spec.name == "AddressClaimed":
            assert pgn == 0xEE00
        elif spec.name == "Request":
            assert pgn == 0xEA00
        elif spec.name in ("TP_CM", "TP_DT"):   # J1939-21's transport protocol
            assert pgn == {"TP_CM": 0xEC00, "TP_DT": 0xEB00}[spec.name]
        else:
            assert 0xFF00 <= pgn <= 0xFFFF, f"{spec.name}: proprietary messages belong in PropB"
        if j1939.is_pdu1(pgn):
            assert j1939.destination_of(spec.frame_id) == j1939.GLOBAL_ADDRESS
        assert j1939.source_of(spec.frame_id) == codec.node_addresses[spec.senders[0]], spec.name


def test_commands_and_parameters_carry_counter_and_checksum():
    codec = machine_codec()
    for spec in codec.messages.values():
        if spec.name.split("_")[0] in ("AuxValveCommand", "JointVelocityReference", "ParamRequest", "ParamResponse",
                                       "ServiceUnlockRequest", "ServiceUnlockResponse", "OperatorCommand",
                                       "OperatorSettings", "OperatorLevers", "ValveDamping"):
            assert spec.has_counter and spec.checksum_byte == spec.length - 1, spec.name


def test_node_addresses_unique_and_valve_addresses_follow_numbers():
    addresses = machine_codec().node_addresses
    assert len(set(addresses.values())) == len(addresses)
    for n in range(4):
        assert addresses[f"Valve{n}"] == 0x80 + n
    assert addresses["ServiceTool"] == 0xF9


def test_rig_bus_ids_are_standard_and_every_participant_can_ack():
    codec = rig_codec()
    for spec in codec.messages.values():
        assert not spec.is_extended and spec.frame_id < 0x800
    tick = codec.message("Tick")
    acks = [s for s in codec.messages.values() if s.name.startswith("TickAck_")]
    assert {a.senders[0] for a in acks} == {"Plant", "Valve0", "Valve1", "Valve2", "Valve3", "Controller",
                                             "Operator", "Recorder", "ServiceTool"}
    assert all(a.frame_id > tick.frame_id for a in acks), "the tick must win arbitration over its acks"
