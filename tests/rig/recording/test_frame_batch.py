"""Recording format 2: a recording's raw frames read back as its published layout says, bad batches are counted
and left out, a newer format is refused by name, and a file without the frame counts still reads."""

import struct

import can
import pytest
from mcap.writer import Writer

from cranehil.rig.operator.scenario import load_scenario
from cranehil.rig.recording import frame_batch
from cranehil.rig.recording.frame_columns import FrameReader
from cranehil.rig.recording.log_reader import LogError, LogFrames
from cranehil.rig.system.assembly import RunOptions, run_scenario
from tests.rig.recording.raw_frames import raw_frames
from tests.rig.system.test_rectangle_run import SHORT

RECORD = struct.Struct("<dIBBH8s")


def _same(a: can.Message, b: can.Message) -> bool:
    return a.equals(b, timestamp_delta=0) and a.channel == b.channel


def test_a_recording_reads_back_as_its_published_layout_says(tmp_path):
    result = run_scenario(load_scenario("rectangle", SHORT), RunOptions(out=tmp_path / "r.mcap"))
    reference = raw_frames(result["mcap"])
    log = LogFrames(result["mcap"])
    frames = list(log)
    assert len(frames) == len(reference) == sum(result["frames"].values()) == log.frame_count
    assert all(_same(a, b) for a, b in zip(frames, reference, strict=True))
    assert {m.channel for m in frames} == {"machine", "rig"} and any(m.is_extended_id for m in frames)
    with open(result["mcap"], "rb") as f:
        assert b"u32 CAN identifier with SocketCAN's flags" in f.read()   # the schema is in the file


def _batch_file(path, payloads, metadata=None):
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        if metadata:
            w.add_metadata(frame_batch.FORMAT_METADATA, metadata)
        sid = w.register_schema(frame_batch.SCHEMA_NAME, frame_batch.SCHEMA_ENCODING, frame_batch.SCHEMA_TEXT)
        cid = w.register_channel("/machine/frames", frame_batch.MESSAGE_ENCODING, sid)
        for k, payload in enumerate(payloads):
            w.add_message(cid, (k + 1) * 10_000_000, payload, 0, k)
        w.finish()


def test_bad_batches_are_counted_and_left_out(tmp_path):
    good = struct.pack("<BBH", 2, 8, 0) + RECORD.pack(0.01, 0x80000000 | 0x0CFF80A0, 3, 0, 0, b"\x03\x00\x4c")
    payloads = [good,
                good[:-1],                                                      # a record cut short
                bytes([3]) + good[1:],                                          # an unknown layout
                bytes([2, 16]) + good[2:],                                      # a width the format has not
                struct.pack("<BBH", 2, 8, 0) + RECORD.pack(0.04, 0x600, 9, 0, 0, bytes(8)),   # 9 bytes in 8
                struct.pack("<BBH", 2, 8, 0) + RECORD.pack(0.05, 0x40000600, 8, 0, 0, bytes(8))]   # remote
    path = tmp_path / "bad.mcap"
    _batch_file(path, payloads)
    reader = FrameReader(path)
    (cols,) = list(reader.batches())
    assert reader.bad == 4 and len(cols) == 2
    assert list(cols.arbitration_id) == [0x0CFF80A0, 0x600] and list(cols.extended) == [True, False]
    assert list(cols.remote) == [False, True] and list(cols.dlc) == [3, 8]
    assert list(cols.data[0, :4]) == [3, 0, 0x4C, 0]
    frames = list(LogFrames(path))
    assert frames[1].is_remote_frame and frames[1].dlc == 8 and frames[1].data == b""
    assert LogFrames(path).frame_count is None   # no frame counts written: unknown, not wrong


def test_a_newer_recording_format_is_refused_by_name(tmp_path):
    path = tmp_path / "future.mcap"
    _batch_file(path, [], metadata={"format": "3"})
    with pytest.raises(LogError, match=r"future\.mcap: recording format '3'"):
        LogFrames(path)
