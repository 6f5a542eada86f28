"""`.mcap` through python-can's own log machinery: Logger, LogReader, can_logconvert and can_player."""

import subprocess
import sys

import can

from cranehil.rig.recording.frame_columns import FrameReader
from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario

FRAMES = [
    can.Message(timestamp=0.001, arbitration_id=0x0CFE3120, data=bytes(range(8)), channel="machine"),
    can.Message(timestamp=0.002, arbitration_id=0x110, is_extended_id=False, data=b"\x01\x02", channel="rig"),
    can.Message(timestamp=0.003, arbitration_id=0x18EAFF20, is_remote_frame=True, dlc=3, channel="machine"),
    can.Message(timestamp=0.004, arbitration_id=0x0, is_error_frame=True, dlc=0, channel="machine"),
    can.Message(timestamp=0.005, arbitration_id=0x18FF8120, data=b"", channel=None),
    can.Message(timestamp=0.006, arbitration_id=0x18FF8220, data=b"\x01\x02", is_fd=True, bitrate_switch=True,
                error_state_indicator=True, channel="machine"),   # CAN FD no longer than a classic frame
    can.Message(timestamp=0.017, arbitration_id=0x18FF8320, data=bytes(range(12)), is_fd=True, channel="machine"),
]


def same(a: can.Message, b: can.Message) -> bool:
    return a.equals(b, timestamp_delta=1e-9, check_channel=False) and (a.channel or "can") == (b.channel or "can")


def test_logger_and_log_reader_round_trip(tmp_path):
    path = tmp_path / "x.mcap"
    with can.Logger(str(path)) as logger:
        for msg in FRAMES:
            logger(msg)
    back = list(can.LogReader(str(path)))
    assert len(back) == len(FRAMES)
    assert all(same(a, b) for a, b in zip(FRAMES, back, strict=True))


def test_logconvert_and_player_use_the_plugin(tmp_path):
    src, asc, again = tmp_path / "x.mcap", tmp_path / "x.asc", tmp_path / "y.mcap"
    with can.Logger(str(src)) as logger:
        for msg in FRAMES[:2]:
            logger(msg)
    for a, b in ((src, asc), (asc, again)):
        proc = subprocess.run([sys.executable, "-m", "can.logconvert", str(a), str(b)], capture_output=True,
                              text=True, timeout=60, check=False)
        assert proc.returncode == 0, proc.stderr
    assert [m.arbitration_id for m in can.LogReader(str(again))] == [0x0CFE3120, 0x110]
    proc = subprocess.run([sys.executable, "-m", "can.player", "-i", "virtual", "--ignore-timestamps", str(src)],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr


def test_a_rig_recording_reads_as_a_python_can_log(tmp_path):
    result = run_scenario(load_scenario("rectangle", ["path.legs_m=[[0.05, 0.0]]", "path.pause_s=0", "settle_s=0"]),
                          RunOptions(out=tmp_path / "r.mcap"))
    frames = list(can.LogReader(result["mcap"]))
    assert len(frames) == sum(result["frames"].values())
    assert {f.channel for f in frames} == {"machine", "rig"}
    times = [f.timestamp for f in frames]
    assert times == sorted(times)


def test_frames_batched_by_the_writer_keep_their_own_log_times(tmp_path):
    """500 frames a second on one channel, batched 10 ms at a time: each frame keeps its own log time, so a time
    window cuts between frames of a batch."""
    path = tmp_path / "fast.mcap"
    with can.Logger(str(path)) as logger:
        for k in range(200):
            logger(can.Message(timestamp=1.0 + 0.002 * k, arbitration_id=0x100 + k, is_extended_id=False,
                               channel="machine"))
    (cols,) = list(FrameReader(path).batches())
    assert len(set(cols.log_time_ns.tolist())) == 200
    window = LogFrames(path, FrameFilter(start_s=0.105, end_s=0.2))
    assert [m.arbitration_id - 0x100 for m in window] == list(range(53, 101))   # 1.106 s to 1.200 s
