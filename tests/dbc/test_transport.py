"""J1939-21's transport protocol, broadcast: packets cut and padded as the standard has them, a transfer put back
together, and every way one breaks (out of sequence, a gap over T1, announced anew, aborted, malformed) counted
and never raised, also for any frames at all (fuzzed). Graded against the standard's numbers and against an
independent implementation's frames (the can-j1939 package's BAM sender)."""

import math

import can
import j1939
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cranehil.dbc import transport
from cranehil.dbc.codec import machine_codec
from cranehil.dbc.dm1_receiver import Dm1Receiver
from cranehil.dbc.errors import ProtocolError
from cranehil.dbc.vocabulary import TpControl

CODEC = machine_codec()
DM1_PGN = 0xFECA


def test_packets_are_seven_bytes_numbered_from_one_the_last_padded_with_ff():
    message = bytes(range(10))
    assert transport.packets(message) == [bytes(range(7)), bytes((7, 8, 9, 0xFF, 0xFF, 0xFF, 0xFF))]
    assert [len(transport.packets(bytes(n))) for n in (9, 14, 15, 1785)] == [2, 2, 3, 255]
    for size in (8, 1786):   # a single frame, and more than 255 packets: not a transfer
        with pytest.raises(ValueError):
            transport.packets(bytes(size))


def test_the_announcement_and_a_packet_encode_as_j1939_21_lays_them_out():
    """TP.CM BAM: control byte 32, size (LE), packets, 0xFF, PGN (LE, 3 bytes); TP.DT: sequence number, 7 bytes."""
    cm = CODEC.encode("TP_CM", transport.bam_values(DM1_PGN, bytes(10)))
    assert cm == bytes((32, 10, 0, 2, 0xFF, 0xCA, 0xFE, 0x00))
    dt = CODEC.encode("TP_DT", transport.dt_values(2, bytes((7, 8, 9, 0xFF, 0xFF, 0xFF, 0xFF))))
    assert dt == bytes((2, 7, 8, 9, 0xFF, 0xFF, 0xFF, 0xFF))
    assert CODEC.arbitration_id(CODEC.message("TP_CM"), 0x81) == 0x1CECFF81   # priority 7, PGN 0xEC00 to global
    assert CODEC.arbitration_id(CODEC.message("TP_DT"), 0x81) == 0x1CEBFF81


def transfer(message: bytes, source: int = 0x81, start_s: float = 0.0, gap_s: float = 0.05):
    """A whole broadcast transfer as decoded (kind, source, values, time) tuples."""
    frames = [("cm", source, transport.bam_values(DM1_PGN, message), start_s)]
    for i, data in enumerate(transport.packets(message), 1):
        frames.append(("dt", source, CODEC.message("TP_DT").decoder(CODEC.encode("TP_DT", transport.dt_values(
            i, data))), start_s + i * gap_s))
    return frames


def feed(rx: transport.Reassembler, frames) -> list:
    done = []
    for kind, source, values, t in frames:
        if kind == "cm":
            rx.on_cm(source, values, t)
        else:
            out = rx.on_dt(source, values, t)
            if out is not None:
                done.append(out)
    return done


def test_a_transfer_is_put_back_together_per_sender_even_interleaved():
    a, b = bytes(range(20)), bytes(range(100, 113))
    rx = transport.Reassembler()
    frames = sorted(transfer(a, 0x80) + transfer(b, 0x81, start_s=0.01), key=lambda f: f[3])
    assert feed(rx, frames) == [(DM1_PGN, b), (DM1_PGN, a)]   # b has 2 packets, a 3
    assert (rx.completed, rx.broken, rx.aborted) == (2, 0, 0)


@pytest.mark.parametrize("how", ["out_of_sequence", "gap_over_t1", "announced_anew", "aborted", "bad_count"])
def test_a_broken_transfer_delivers_nothing_and_is_counted(how):
    frames = transfer(bytes(range(20)))
    if how == "out_of_sequence":
        frames = [frames[0], frames[2], frames[1], frames[3]]
    elif how == "gap_over_t1":
        frames[2] = (*frames[2][:3], frames[1][3] + transport.T1_S + 0.01)
    elif how == "announced_anew":
        frames.insert(2, frames[0])
    elif how == "aborted":
        frames.insert(2, ("cm", 0x81, {"ControlByte": TpControl.Abort, "AbortReason": 3, "TransferredPgn": DM1_PGN},
                          0.07))
    else:
        frames[0] = ("cm", 0x81, {**frames[0][2], "BamPackets": 4}, 0.0)
    rx = transport.Reassembler()
    done = feed(rx, frames)
    if how == "announced_anew":   # the second announcement starts afresh: its packets 2, 3 come after packet 1
        assert done == [] and rx.broken == 2
    else:
        assert done == [] and (rx.broken, rx.aborted) == ((0, 1) if how == "aborted" else (1, 0))


def test_a_transfer_left_waiting_longer_than_t1_is_given_up():
    rx = transport.Reassembler()
    feed(rx, transfer(bytes(range(20)))[:2])
    rx.expire(0.05 + transport.T1_S - 0.01)
    assert rx.broken == 0
    rx.expire(0.05 + transport.T1_S + 0.01)
    assert rx.broken == 1 and feed(rx, transfer(bytes(range(20)))[2:]) == []


def test_an_independent_bam_sender_is_reassembled(tmp_path):
    """can-j1939 (not cranehil) sends a 26-byte DM1 by BAM on a virtual bus: its frames, decoded by the DBC and
    fed to the DM1 receiver, give back the same bytes' DTCs."""
    channel = f"tp-{tmp_path.name}"
    listener = can.Bus(interface="virtual", channel=channel)
    ecu = j1939.ElectronicControlUnit()
    ecu.connect(interface="virtual", channel=channel)
    try:
        dtcs = [(520192 + i, 9, i + 1) for i in range(6)]
        payload = [0x04, 0xFF] + [b for spn, fmi, oc in dtcs for b in j1939.DTC(spn=spn, fmi=fmi, oc=oc)
                                  .dtc.to_bytes(4, "little")]
        ecu.send_pgn(0, 0xFE, 0xCA, 7, 0x81, payload)
        frames = []
        while len(frames) < 1 + math.ceil(len(payload) / 7):
            msg = listener.recv(timeout=5.0)
            assert msg is not None, "can-j1939 sent no more frames"
            frames.append(msg)
    finally:
        ecu.disconnect()
        listener.shutdown()
    receiver = Dm1Receiver()
    got = [receiver.feed(CODEC.decode_message(m), m.timestamp) for m in frames]
    assert got[:-1] == [None] * (len(frames) - 1)
    source, received = got[-1]
    assert source == 0x81 and [(d.spn, d.fmi, d.occurrences) for d in received] == dtcs


FRAME = st.tuples(st.sampled_from(["TP_CM", "TP_DT"]), st.sampled_from([0x80, 0x81, 0x20]),
                  st.binary(min_size=8, max_size=8), st.floats(0.0, 0.3))


@settings(max_examples=300, deadline=None)
@given(st.lists(FRAME, max_size=60), st.lists(st.integers(0, 59), max_size=5))
def test_any_frames_are_survived_and_every_transfer_is_accounted_for(frames, announce_at):
    """Random bytes in TP.CM and TP.DT frames (some made valid announcements of DM1): nothing raises but the
    codec's own ProtocolError for bytes that are no message, and every completed, broken, aborted or still open
    transfer was announced."""
    receiver, now, announced = Dm1Receiver(), 0.0, 0
    for i, (name, source, data, dt) in enumerate(frames):
        if i in announce_at and name == "TP_CM":
            data = CODEC.encode("TP_CM", transport.bam_values(DM1_PGN, bytes(8 + data[0] % 40 + 1)))
        now += dt
        try:
            decoded = CODEC.decode(CODEC.arbitration_id(CODEC.message(name), source), data, True)
        except ProtocolError:
            continue
        announced += name == "TP_CM" and int(decoded.values["ControlByte"]) == TpControl.BAM
        receiver.feed(decoded, now)
    rx = receiver.transport
    assert rx.completed + rx.aborted + len(rx._open) <= announced
