"""Export of a rig recording: BLF, ASC and candump logs that python-can reads back frame for frame, CSV of the
decoded signals, filters, and clear errors on bad input."""

import csv
import resource
import signal
import subprocess
import sys
from pathlib import Path

import can
import pytest

from cranehil.cli import main
from cranehil.rig.recording.log_reader import FrameFilter, LogError, LogFrames
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.export import export
from tests.refusal import refused

SHORT = ["path.legs_m=[[0.1, 0.0]]", "path.pause_s=0", "lead_in_s=0.3", "settle_s=0.2"]
FIXTURE = Path(__file__).parent / "fixtures" / "line-short.mcap"   # a stored recording, 3.99 s long


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "run.mcap"
    run_scenario(load_scenario("rectangle", SHORT), RunOptions(out=out))
    return out


@pytest.mark.parametrize("suffix", [".blf", ".asc", ".log"])
def test_python_can_reads_the_export_back_frame_for_frame(log, tmp_path, suffix):
    target = tmp_path / f"x{suffix}"
    report = export(LogFrames(log, FrameFilter(buses={"machine"})), target)
    original = list(LogFrames(log, FrameFilter(buses={"machine"})))
    back = list(can.LogReader(str(target)))
    assert report.frames == len(original) == len(back) > 500
    for a, b in zip(original, back, strict=True):
        assert (a.arbitration_id, bytes(a.data), a.is_extended_id) == (b.arbitration_id, bytes(b.data),
                                                                        b.is_extended_id)
        assert b.timestamp - back[0].timestamp == pytest.approx(a.timestamp - original[0].timestamp, abs=1e-5)


def test_csv_has_the_decoded_signals_and_filters_apply(log, tmp_path):
    target = tmp_path / "x.csv"
    report = export(LogFrames(log, FrameFilter(messages={"ShoulderAngle", "PlantTool"}, start_s=0.5)), target)
    with open(target) as f:
        rows = list(csv.DictReader(f))
    assert report.rows == len(rows) > 50 and report.undecoded == 0
    assert {r["message"] for r in rows} == {"ShoulderAngle", "PlantTool"}
    assert {r["bus"] for r in rows} == {"machine", "rig"}
    assert min(float(r["time_s"]) for r in rows) >= 0.5
    angles = [float(r["value"]) for r in rows if r["signal"] == "ShoulderAngle"]
    assert all(abs(a - 0.5236) < 0.02 for a in angles)   # the rectangle's shoulder is held at 30°


def test_bad_input_names_the_file(log, tmp_path, capsys):
    with pytest.raises(LogError, match="no such file"):
        LogFrames(tmp_path / "missing.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(LogError, match=r"junk\.mcap: not a readable MCAP file"):
        LogFrames(junk)
    with pytest.raises(LogError, match="no bus can9"):
        LogFrames(log, FrameFilter(buses={"can9"}))
    assert main(["export", str(log), "--to", str(tmp_path / "x.xlsx")]) == 2
    assert "cannot export to .xlsx (formats: .asc, .blf, .csv, .log)" in capsys.readouterr().err
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(log.read_bytes()[: len(log.read_bytes()) // 2])
    with pytest.raises(LogError, match=r"cut\.mcap: .*cut short, `cranehil recover` makes it whole"):
        LogFrames(cut)


@pytest.mark.parametrize(("options", "named"), [
    (["--message", "NoSuchMsg"], "--message NoSuchMsg: no such message in the DBC files"),
    (["--start", "5", "--end", "1"], "--end 1: must be after --start (5 s)"),
    (["--start", "-1"], "--start -1: must be 0 s or later"),
])
def test_bad_filters_are_refused_before_anything_is_written(log, tmp_path, capsys, options, named):
    target = tmp_path / "old.csv"
    target.write_text("the last export")
    assert main(["export", str(log), "--to", str(target), *options]) == 2
    assert named in capsys.readouterr().err
    assert target.read_text() == "the last export"
    assert main(["replay", str(log), *options]) == 2
    assert named in capsys.readouterr().err


def _small_disk():
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # writes past the limit fail with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))


def test_an_export_that_fails_halfway_leaves_the_old_file_and_no_part(log, tmp_path):
    """A disk that fills up (a file-size limit) halfway through the export."""
    target = tmp_path / "old.csv"
    target.write_text("the last export")
    proc = subprocess.run([sys.executable, "-m", "cranehil", "export", str(log), "--to", str(target)],
                          capture_output=True, text=True, timeout=120, check=False, preexec_fn=_small_disk)
    assert proc.returncode != 0 and "File too large" in proc.stderr
    assert target.read_text() == "the last export" and sorted(p.name for p in tmp_path.iterdir()) == ["old.csv"]


def test_stock_cantools_decodes_every_frame_of_a_runs_candump_export(log, tmp_path):
    """DM1 and AddressClaimed come from the controller and from every valve: stock tools match the whole
    identifier, so the DBC spells them out per sender (our codec takes the copies as the one message)."""
    from cranehil.dbc import MACHINE_DBC

    candump = tmp_path / "machine.log"
    assert main(["export", str(log), "--to", str(candump), "--bus", "machine"]) == 0
    with candump.open() as f:
        proc = subprocess.run([sys.executable, "-m", "cantools", "decode", str(MACHINE_DBC)], stdin=f,
                              capture_output=True, text=True, timeout=120, check=True)
    frames = candump.read_text().count("\n")
    senders = {line.split()[2].split("#")[0][-2:] for line in candump.read_text().splitlines()
               if "#" in line and line.split()[2][2:6] in ("FECA", "EEFF")}   # DM1 and AddressClaimed
    assert {"20", "80", "81", "82", "83"} <= senders
    assert frames > 500 and proc.stdout.count(" ::") == frames and proc.stdout.count("Unknown frame") == 0


def test_a_start_past_the_end_is_refused_naming_the_length_and_nothing_is_written(tmp_path, capsys):
    target = tmp_path / "x.csv"
    err = refused(["export", str(FIXTURE), "--to", str(target), "--start", "100"], capsys)
    assert f"--start 100: after the end of {FIXTURE}, which is 3.99 s long" in err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(("bus", "dbc"), [("machine", "crane.dbc"), ("rig", "rig.dbc")])
def test_stock_cantools_decodes_every_frame_of_a_bus_with_its_dbc(log, tmp_path, capsys, bus, dbc):
    """As the README says: each bus's candump export decodes frame for frame with that bus's DBC, read by stock
    cantools (J1939 frames matched by PGN, as its decode tool does), none unknown."""
    import cantools
    target = tmp_path / f"{bus}.log"
    assert main(["export", str(log), "--bus", bus, "--to", str(target)]) == 0
    capsys.readouterr()
    db = cantools.database.load_file(Path(__file__).parents[2] / "dbc" / dbc)
    frames = [m for m in can.LogReader(str(target)) if not m.is_error_frame]
    decoded = [db.decode_message(m.arbitration_id, bytes(m.data), allow_truncated=False) for m in frames]
    assert len(decoded) == len(frames) > 500 and all(decoded)
