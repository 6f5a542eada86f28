"""The columnar reader and decoder give what the per-frame path gives: the same frames, the same values,
the same rejections, whatever the chunk compression."""

from collections import Counter, defaultdict
from pathlib import Path

import can
import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from cranehil.dbc.checksum import message_checksum
from cranehil.dbc.codec import bus_codecs, machine_codec
from cranehil.dbc.errors import ProtocolError
from cranehil.rig.recording import frame_batch
from cranehil.rig.recording.frame_columns import FrameReader
from cranehil.rig.recording.log_reader import LogError
from cranehil.rig.recording.signal_columns import SignalColumns
from tests.rig.recording.recorded import raw_frames

FIXTURE = Path(__file__).parents[2] / "tools" / "fixtures" / "line-short.mcap"


def _batch_of_one(msg: can.Message) -> tuple[int, bytes]:
    """A frame alone in a format-2 batch, at its log time (ns)."""
    t = round(msg.timestamp * 1e9)
    ident = frame_batch.can_id(msg.arbitration_id, msg.is_extended_id, msg.is_remote_frame, msg.is_error_frame)
    return t, frame_batch.encode_batch(t, [(t, t, ident, msg.dlc, bytes(msg.data), 0)])


def _columnar(path, min_frames=1 << 16):
    reader = FrameReader(path)
    decoders = {b: SignalColumns(reader.log.codecs[b]) for b in reader.buses}
    values = defaultdict(list)
    for batch in reader.batches(min_frames):
        for i, bus in enumerate(reader.buses):
            for m in decoders[bus].decode(batch, i):
                values[(bus, m.name)].append(m)
    return reader, decoders, values


def _per_frame(path):
    """The reference: frames read independently (`raw_frames`), decoded one by one by the codec."""
    codecs = bus_codecs()
    values, rejected = defaultdict(list), Counter()
    for msg in raw_frames(path):
        try:
            d = codecs[msg.channel].decode_message(msg)
        except ProtocolError:
            rejected[msg.channel] += 1
            continue
        values[(msg.channel, d.name)].append((d.source, d.values))
    return values, rejected


def test_a_rig_recording_decodes_to_the_codecs_values_in_small_batches():
    reader, _, got = _columnar(FIXTURE, min_frames=1000)
    want, rejected = _per_frame(FIXTURE)
    assert sum(1 for _ in reader.batches(1000)) >= 4 and reader.bad == 0
    assert got.keys() == want.keys() and not rejected
    for key, rows in want.items():
        sources = np.concatenate([m.source for m in got[key]])
        assert list(sources) == [-1 if s is None else s for s, _ in rows]
        for signal in rows[0][1]:
            column = np.concatenate([m.signals[signal] for m in got[key]])
            assert np.array_equal(column, [v[signal] for _, v in rows], equal_nan=True), (key, signal)


def _frames(codec):
    """Good frames, and one of each kind the codec rejects or ignores."""
    spec = codec.message("AuxValveCommand_0")
    arb = codec.arbitration_id(spec, 0x20)
    good = codec.encode("AuxValveCommand_0", {"PortFlowCommand": 40.0, "ValveState": 1, "FailSafeMode": 0,
                                              "PortFlowCommandExt": 40.0, "Counter": 3})
    bad_crc = bytearray(good)
    bad_crc[spec.checksum_byte] ^= 0x55
    too_big = bytearray(good)
    too_big[2:4] = b"\xff\xff"   # PortFlowCommandExt 131 % > 100 %, with a right checksum
    too_big[spec.checksum_byte] = message_checksum(spec.key, bytes(too_big), spec.checksum_byte)

    def frame(t, data=good, **kw):
        return can.Message(timestamp=t, arbitration_id=kw.pop("arb", arb), data=data, is_extended_id=True,
                           channel="machine", **kw)

    return [frame(0.01), frame(0.02), frame(0.03), frame(0.04, bytes(bad_crc)), frame(0.05, good[:5]),
            frame(0.06, bytes(too_big)), frame(0.07, arb=0x1ABCDE00), frame(0.08, b"", is_remote_frame=True),
            can.Message(timestamp=0.09, is_error_frame=True, channel="machine")]


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE])
def test_bad_frames_are_rejected_as_the_codec_does_under_any_compression(tmp_path, compression):
    codec = machine_codec()
    path = tmp_path / "bad.mcap"
    with open(path, "wb") as f:
        w = Writer(f, compression=compression, chunk_size=512)
        w.start()
        sid = w.register_schema(frame_batch.SCHEMA_NAME, frame_batch.SCHEMA_ENCODING, frame_batch.SCHEMA_TEXT)
        cid = w.register_channel("/machine/frames", frame_batch.MESSAGE_ENCODING, sid)
        for k, msg in enumerate(_frames(codec)):
            w.add_message(cid, *_batch_of_one(msg), 0, k)
        w.finish()
    reader, decoders, got = _columnar(path)
    want, rejected = _per_frame(path)
    assert reader.bad == 0
    assert len(got[("machine", "AuxValveCommand_0")][0].t) == len(want[("machine", "AuxValveCommand_0")]) == 3
    assert got[("machine", "AuxValveCommand_0")][0].signals["PortFlowCommandExt"] == pytest.approx([40.0] * 3)
    # checksum, length and range, as the codec; the per-frame path also fails on the unknown identifier and
    # on the remote and error frames, which the columns count as unknown and leave out
    assert decoders["machine"].rejected["AuxValveCommand_0"] == 3 == rejected["machine"] - 3
    assert decoders["machine"].unknown == 1


def test_a_file_cut_short_is_refused_by_name(tmp_path):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(FIXTURE.read_bytes()[:200_000])
    with pytest.raises(LogError, match=r"cut\.mcap"):
        FrameReader(cut)
