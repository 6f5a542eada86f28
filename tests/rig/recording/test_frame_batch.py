"""Recording format 2: a recording's raw frames read back as its published layout says, bad batches are counted
and left out, a newer format is refused by name, and a file without the frame counts still reads."""

import struct

import can
import pytest
from mcap.writer import Writer

from cranehil.rig.recording import frame_batch
from cranehil.rig.recording.frame_columns import FrameReader
from cranehil.rig.recording.log_reader import LogError, LogFrames
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from tests.rig.recording.recorded import raw_frames
from tests.rig.system.test_rectangle_run import SHORT


def _batch(frames, width=8, version=2, count=None):
    """Frames (log time offset ns, identifier with flags, length, data) in the published columns, built here;
    the bus timestamps 1 ms after the log times."""
    n = len(frames)
    logged, idents, lengths, data = zip(*frames, strict=True)
    return (struct.pack("<BBHI", version, width, 0, n if count is None else count)
            + struct.pack(f"<{n}q", *logged) + struct.pack(f"<{n}q", *[1_000_000] * n)
            + struct.pack(f"<{n}I", *idents) + bytes(lengths) + bytes(n)
            + b"".join(d.ljust(width, b"\0") for d in data))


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
        assert b"CAN identifier with SocketCAN's flags" in f.read()   # the schema is in the file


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
    good = [(-2_000_000, 0x80000000 | 0x0CFF80A0, 3, b"\x03\x00\x4c")]
    payloads = [_batch(good),
                _batch(good)[:-1],                                     # cut short
                _batch(good, count=2),                                 # more frames than it holds
                _batch(good, version=3),                               # an unknown layout
                _batch(good, width=16),                                # a width the format has not
                _batch([(0, 0x600, 9, bytes(8))]),                     # 9 bytes in 8
                _batch([(0, 0x40000600, 8, b"")])]                     # a remote frame, DLC 8
    path = tmp_path / "bad.mcap"
    _batch_file(path, payloads)
    reader = FrameReader(path)
    (cols,) = list(reader.batches())
    assert reader.bad == 5 and len(cols) == 2
    assert list(cols.log_time_ns) == [8_000_000, 70_000_000]   # the message's log time plus the frame's offset
    assert list(cols.timestamp_s) == pytest.approx([0.009, 0.071])   # and the bus timestamp 1 ms later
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


def test_data_past_a_frames_length_is_not_kept_and_never_spoils_its_batch(tmp_path):
    """A frame that claims 8 bytes and carries 12 (python-can lets it, unchecked) is kept with its 8; the frames
    beside it in the batch read back whole."""
    path = tmp_path / "odd.mcap"
    with can.Logger(str(path)) as logger:
        logger(can.Message(timestamp=1.0, arbitration_id=0x100, is_extended_id=False, dlc=8, data=bytes(range(12)),
                           check=False, channel="machine"))
        logger(can.Message(timestamp=1.001, arbitration_id=0x101, is_extended_id=False, data=b"\x07",
                           channel="machine"))
    frames = list(LogFrames(path))
    assert [(m.arbitration_id, bytes(m.data)) for m in frames] == [(0x100, bytes(range(8))), (0x101, b"\x07")]
