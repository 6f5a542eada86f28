"""Recorder crash safety: a run records beside its output and puts the file in place when it has finished; SIGTERM
finishes the partial file (exit 143), SIGKILL of the run and its writer loses at most the last chunk, a full disk
stops cleanly; the last good recording is never lost."""

import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from cranehil.tools.recover import recover

RUN = [sys.executable, "-m", "cranehil.cli", "run", "rectangle"]


def start(out, **kwargs):
    return subprocess.Popen([*RUN, "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kwargs)


def wait_for_file(path, size, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and path.stat().st_size > size:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} never grew past {size} bytes")


def summary_and_count(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        return summary, sum(summary.statistics.channel_message_counts.values())


@pytest.mark.slow
def test_sigterm_finishes_the_partial_recording_and_keeps_the_last_good_one(tmp_path):
    out = tmp_path / "term.mcap"
    out.write_bytes(b"the last good run")
    part = tmp_path / "term.partial.mcap"
    proc = start(out)
    wait_for_file(part, 300_000)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "interrupted" in err and str(part) in err
    summary, count = summary_and_count(part)   # finished: summary and indexes written
    assert summary is not None and count > 1000
    assert out.read_bytes() == b"the last good run"


@pytest.mark.slow
def test_sigkill_of_the_whole_run_leaves_a_partial_file_that_recovers(tmp_path):
    """The run and its forked writer killed at once: the file is cut, and recovery loses at most the last
    second (the writer finishes a chunk at least once a second)."""
    out, fixed = tmp_path / "kill.mcap", tmp_path / "fixed.mcap"
    part = tmp_path / "kill.partial.mcap"
    proc = start(out, start_new_session=True)
    wait_for_file(part, 600_000)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert not out.exists()
    size_at_kill = part.stat().st_size
    report = recover(part, fixed)
    summary, count = summary_and_count(fixed)
    assert count == report.messages > 5000
    assert {"/machine/frames", "/rig/frames"} <= {c.topic for c in summary.channels.values()}
    with open(fixed, "rb") as f:
        assert {a.name for a in make_reader(f).iter_attachments()} >= {"crane.dbc", "rig.dbc"}
    # chunks are finished at least every simulated second (and every 256 KiB): little is lost
    assert fixed.stat().st_size > 0.5 * size_at_kill


def _limit_file_size():
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes past the limit fail with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (700_000, 700_000))


@pytest.mark.slow
def test_full_disk_stops_the_recording_with_a_clear_error_and_keeps_what_was_written(tmp_path):
    out, fixed = tmp_path / "full.mcap", tmp_path / "fixed.mcap"
    part = tmp_path / "full.partial.mcap"
    proc = start(out, preexec_fn=_limit_file_size)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert "recording stopped at t =" in err and str(part) in err
    assert part.stat().st_size <= 700_000 and not out.exists()
    report = recover(part, fixed)
    assert report.messages > 1000


def test_recover_command_on_a_truncated_file(tmp_path):
    from cranehil.rig.scenario import load_scenario
    from cranehil.rig.system.assembly import RunOptions, run_scenario

    whole = tmp_path / "whole.mcap"
    run_scenario(load_scenario("rectangle", ["path.legs_m=[[0.2, 0.0]]", "path.pause_s=0"]), RunOptions(out=whole))
    cut = tmp_path / "cut.mcap"
    data = whole.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    proc = subprocess.run([sys.executable, "-m", "cranehil.cli", "recover", str(cut)], capture_output=True, text=True,
                          timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    recovered = tmp_path / "cut-recovered.mcap"
    assert f"{recovered}: " in proc.stdout and "messages on" in proc.stdout
    _, count = summary_and_count(recovered)
    _, full = summary_and_count(whole)
    assert 0.3 * full < count < full
    proc = subprocess.run([sys.executable, "-m", "cranehil.cli", "recover", str(tmp_path / "absent.mcap")],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2 and "no such file" in proc.stderr


@pytest.mark.parametrize("content", [b"", b"timestamp,signal\n0.0,1.0\n"])
def test_recover_refuses_what_is_not_mcap_and_writes_nothing(tmp_path, content, capsys):
    from cranehil.cli import main

    source, target = tmp_path / "in.mcap", tmp_path / "out.mcap"
    source.write_bytes(content)
    assert main(["recover", str(source), str(target)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err and not target.exists()


@pytest.mark.parametrize("command", ["run", "up"])
def test_a_run_that_cannot_start_keeps_the_last_recording_and_says_so_once(tmp_path, command):
    out = tmp_path / "line-seed1.mcap"
    out.write_bytes(b"the last good run")
    bus = ["--bus", "socketcan:vcan9"] + (["--rig-bus", "virtual"] if command == "up" else [])
    proc = subprocess.run([sys.executable, "-m", "cranehil", command, "line", *bus, "--out", str(out)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2 and proc.stderr.count("cannot open bus socketcan:vcan9") == 1, proc.stderr
    assert out.read_bytes() == b"the last good run" and sorted(p.name for p in tmp_path.iterdir()) == [out.name]


def test_a_partial_recording_left_by_a_killed_run_is_not_recorded_over(tmp_path, capsys):
    from cranehil.cli import main

    part = tmp_path / "line.partial.mcap"
    part.write_bytes(b"\x89MCAP0\r\n what a killed run left")
    assert main(["run", "line", "--out", str(tmp_path / "line.mcap")]) == 2
    assert "`cranehil recover` it" in capsys.readouterr().err
    assert part.read_bytes() == b"\x89MCAP0\r\n what a killed run left" and not (tmp_path / "line.mcap").exists()


def test_recover_refuses_an_existing_out_unless_forced(tmp_path, capsys):
    from cranehil.cli import main
    from tests.refusal import refused

    source, target = tmp_path / "in.mcap", tmp_path / "out.mcap"
    source.write_bytes((Path(__file__).parents[2] / "tools" / "fixtures" / "line-short.mcap").read_bytes())
    target.write_bytes(b"a complete recording")
    err = refused(["recover", str(source), str(target)], capsys)
    assert f"{target}: exists" in err and "--force" in err and target.read_bytes() == b"a complete recording"
    assert main(["recover", str(source), str(target), "--force"]) == 0
    _, count = summary_and_count(target)
    assert count > 1000
