"""The writer process: the same file as writing in the process, a dying writer reported, the parent's death
survived with a whole file."""

import os
import signal
import subprocess
import sys
import time

import can
import pytest
from mcap.reader import make_reader

from cranehil.dbc.codec import bus_codecs
from cranehil.rig.recording.recorder import RecorderNode
from cranehil.runtime.priority import BACKGROUND_NICE

SENSOR = bus_codecs()["machine"].node_addresses["ShoulderSensor"]


def _frames(codecs, n_ticks):
    """A few ticks of traffic on both buses, one frame the DBC does not know among them."""
    for k in range(n_ticks):
        now = k * 0.01
        angle = {"ShoulderAngle": 0.001 * k, "Counter": k % 16, "SensorStatus": 0}
        yield now, "machine", codecs["machine"].encode_frame("ShoulderAngle", angle, source=SENSOR)
        yield now, "rig", codecs["rig"].encode_frame("PlantTool", {"ToolX": 1.0 + 0.01 * k, "ToolY": 2.0})
        if k == 3:
            yield now, "machine", can.Message(arbitration_id=0x7AB, is_extended_id=False, data=b"\x01")


def _record(path, background, n_ticks=300):
    codecs = bus_codecs()
    rec = RecorderNode(codecs, path, attachments=[], metadata={"seed": "1"}, background=background)
    for now, bus, msg in _frames(codecs, n_ticks):
        if now > rec.now:
            rec.step(rec.now)
        rec.now = now
        rec.handle_frame(bus, msg)
    rec.close()
    return rec


def test_the_writer_process_writes_the_same_bytes_as_this_process(tmp_path):
    inline = _record(tmp_path / "inline.mcap", background=False)
    forked = _record(tmp_path / "forked.mcap", background=True)
    assert inline.error is None and forked.error is None
    assert (tmp_path / "inline.mcap").read_bytes() == (tmp_path / "forked.mcap").read_bytes()
    with open(tmp_path / "forked.mcap", "rb") as f:
        counts = make_reader(f).get_summary().statistics.channel_message_counts
    assert sum(counts.values()) == 2 * 600 + 1   # raw + decoded, and the unknown (foreign) frame raw


def test_a_writer_that_dies_is_reported_and_the_recording_stops(tmp_path):
    codecs = bus_codecs()
    rec = RecorderNode(codecs, tmp_path / "dead.mcap", attachments=[], metadata={})
    child = rec._recording._child
    os.kill(child.pid, signal.SIGKILL)
    child.join(10)
    rec.handle_frame("rig", codecs["rig"].encode_frame("PlantTool", {"ToolX": 1.0, "ToolY": 2.0}))
    rec.step(1.0)   # the hand-over finds the pipe broken
    rec.close()
    assert rec.error is not None
    assert "writer process died" in str(rec.error) and "dead.mcap" in str(rec.error)
    assert f"exit status {-signal.SIGKILL}" in str(rec.error)


def _nice(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as f:
        return int(f.read().rsplit(")", 1)[1].split()[16])   # field 19, after the command's name


def test_the_writer_of_a_real_time_run_runs_at_a_lower_priority_than_the_nodes(tmp_path):
    """Niced behind a real-time run (where the parent is not niced already), as the nodes in a simulated one."""
    if _nice(os.getpid()) > 19 - BACKGROUND_NICE:
        pytest.skip("this process is niced too far already to see the writer's")
    niced = {}
    for sim_time in (False, True):
        rec = RecorderNode(bus_codecs(), tmp_path / f"nice-{sim_time}.mcap", attachments=[], metadata={},
                           sim_time=sim_time)
        try:
            child, deadline = rec._recording._child.pid, time.monotonic() + 2.0
            while _nice(child) == _nice(os.getpid()) and time.monotonic() < deadline:
                time.sleep(0.01)   # it lowers its own priority first thing, if at all
            niced[sim_time] = _nice(child) - _nice(os.getpid())
        finally:
            rec.close()
    assert niced == {False: BACKGROUND_NICE, True: 0}


CHILD = r"""
import sys, time
from cranehil.dbc.codec import bus_codecs
from cranehil.rig.recording.recorder import RecorderNode
codecs = bus_codecs()
rec = RecorderNode(codecs, sys.argv[1], attachments=[], metadata={})
for k in range(200):
    rec.now = k * 0.01
    rec.handle_frame("rig", codecs["rig"].encode_frame("PlantTool", {"ToolX": 1.0, "ToolY": 2.0}))
    rec.step(rec.now)
rec._recording.flush(rec.now)
print("written", flush=True)
time.sleep(60)
"""


@pytest.mark.slow
def test_a_killed_parent_leaves_a_whole_file_with_every_frame_handed_over(tmp_path):
    out = tmp_path / "orphan.mcap"
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(out)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "written"
    proc.kill()
    proc.wait(10)
    deadline = time.monotonic() + 30
    summary = None
    while summary is None and time.monotonic() < deadline:   # the orphaned writer sees end-of-file and finishes
        time.sleep(0.1)
        with open(out, "rb") as f:
            try:
                summary = make_reader(f).get_summary()
            except Exception:  # not finished yet: the summary is written last
                summary = None
    assert summary is not None
    assert sum(summary.statistics.channel_message_counts.values()) == 2 * 200


def test_a_message_cut_short_ends_the_recording_with_what_came_whole(tmp_path):
    """A parent interrupted in the middle of a send leaves a truncated message: the writer finishes the file."""
    codecs = bus_codecs()
    rec = RecorderNode(codecs, tmp_path / "cut.mcap", attachments=[], metadata={})
    for k in range(10):
        rec.now = k * 0.01
        rec.handle_frame("rig", codecs["rig"].encode_frame("PlantTool", {"ToolX": 1.0, "ToolY": 2.0}))
        rec.step(rec.now)
    rec._recording.flush(rec.now)
    tx = rec._recording._tx
    os.write(tx.fileno(), (1000).to_bytes(4, "big") + b"\x80\x05 part of a pickle")   # a length, then too little
    rec.close()
    assert rec.error is None
    with open(tmp_path / "cut.mcap", "rb") as f:
        assert sum(make_reader(f).get_summary().statistics.channel_message_counts.values()) == 2 * 10
