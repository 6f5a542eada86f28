"""The columnar reader and decoder give what the per-frame path gives: the same frames, the same values,
the same rejections, whatever the chunk compression or the JSON's key order."""

import json
from collections import Counter, defaultdict
from pathlib import Path

import can
import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from cranehil.dbc.checksum import message_checksum
from cranehil.dbc.codec import bus_codecs, machine_codec
from cranehil.dbc.errors import ProtocolError
from cranehil.rig.recording.frame_columns import FrameReader
from cranehil.rig.recording.log_reader import LogError
from cranehil.rig.recording.signal_columns import SignalColumns
from tests.rig.recording.recorded import raw_frames

FIXTURE = Path(__file__).parents[2] / "tools" / "fixtures" / "line-short.mcap"   # recording format 1 (JSON)
FORMAT_1 = "cranehil.CanFrame"


def _json_frame(msg: can.Message) -> bytes:
    """A frame as format 1 wrote it."""
    return json.dumps({"timestamp": msg.timestamp, "id": msg.arbitration_id, "extended": msg.is_extended_id,
                       "dlc": msg.dlc, "data": bytes(msg.data).hex(), "error": msg.is_error_frame,
                       "remote": msg.is_remote_frame}).encode()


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
        sid = w.register_schema(FORMAT_1, "jsonschema", b"{}")
        cid = w.register_channel("/machine/frames", "json", sid)
        for k, msg in enumerate(_frames(codec)):
            w.add_message(cid, round(msg.timestamp * 1e9), _json_frame(msg), 0, k)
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


def test_json_in_any_key_order_and_broken_json(tmp_path):
    path = tmp_path / "order.mcap"
    texts = [b'{ "data": "0102", "remote": false, "dlc": 2, "id": 1536, "error": false, "extended": false, '
             b'"timestamp": 1.5e-2 }',
             b'{"timestamp":0.02,"id":1536,"extended":false,"dlc":2,"data":"0x","error":false,"remote":false}',
             b'{"timestamp":0.03,"id":1536}']
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(FORMAT_1, "jsonschema", b"{}")
        cid = w.register_channel("/machine/frames", "json", sid)
        for k, text in enumerate(texts):
            w.add_message(cid, (k + 1) * 10_000_000, text, 0, k)
        w.finish()
    reader = FrameReader(path)
    (batch,) = list(reader.batches())
    assert reader.bad == 2 and len(batch) == 1
    assert batch.timestamp_s[0] == pytest.approx(0.015) and batch.arbitration_id[0] == 1536
    assert batch.dlc[0] == 2 and list(batch.data[0, :3]) == [1, 2, 0] and not batch.extended[0]


def test_a_file_cut_short_is_refused_by_name(tmp_path):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(FIXTURE.read_bytes()[:200_000])
    with pytest.raises(LogError, match=r"cut\.mcap"):
        FrameReader(cut)
