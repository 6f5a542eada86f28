"""`cranehil test`: scenario files as a suite on Dask, a verdict table, JUnit XML that names what failed and by
how much, exit 1 for a failed check or a crashed run and 2 for bad input (with nothing written)."""

import json
import xml.etree.ElementTree as ET

import pytest
from mcap.reader import make_reader

from cranehil.cli import main
from cranehil.rig.operator.bundled import SUITE_DIR
from cranehil.tools.suite import plan_cases

DROP = (SUITE_DIR / "command-drop.toml").read_text()


@pytest.fixture
def suite(tmp_path):
    """Two cases: the bundled command drop, and the same with a fail-safe limit (50 ms) the valve cannot meet."""
    folder = tmp_path / "suite"
    folder.mkdir()
    (folder / "a-drop.toml").write_text(DROP)
    tight = DROP.replace('name = "command-drop"', 'name = "command-drop-tight"').replace(
        "within_s = 0.22\nvalve_state", "within_s = 0.05\nvalve_state")
    assert tight != DROP
    (folder / "b-tight.toml").write_text(tight)
    return folder


@pytest.mark.slow
def test_a_case_whose_checks_hold_without_its_fault_is_vacuous_and_fails(tmp_path, capsys, dask_cluster):
    """The load drop as it was first written: a bound on the spring-back and a stop, both of which a crane that
    keeps its load meets. Reported vacuous (verdict line, JUnit failure, exit 1); `--no-vacuity-check` passes it."""
    text = (SUITE_DIR / "load-drop.toml").read_text()
    weak = text.replace("tool_excursion_min_m = 0.04\n", "")
    assert weak != text
    case = tmp_path / "load-drop.toml"
    case.write_text(weak)
    junit = tmp_path / "suite.xml"
    where = ["--scheduler", dask_cluster.scheduler.address]
    assert main(["test", str(case), "--junit", str(junit), *where]) == 1
    out = capsys.readouterr().out
    (line,) = [row for row in out.splitlines() if "without its faults" in row]
    assert line.rstrip().endswith("VACUOUS") and "2 of 2 hold" in line
    message = ET.parse(junit).getroot().find(".//failure").get("message")
    assert message.startswith("vacuous") and "tool_excursion" not in message   # every check passed with the fault
    assert main(["test", str(case), "--no-vacuity-check", *where]) == 0
    assert "without its faults" not in capsys.readouterr().out


def test_the_default_suite_is_the_bundled_one():
    cases = plan_cases([], [])
    assert len(cases) == len(list(SUITE_DIR.glob("*.toml"))) >= 21
    assert {c.name for c in cases} >= {"command-drop", "hose-burst", "sensor-drift"}


@pytest.mark.slow
def test_a_failed_check_is_exit_1_with_its_measured_value_in_the_table_and_the_junit(suite, tmp_path, capsys,
                                                                                     dask_cluster):
    junit = tmp_path / "out" / "suite.xml"
    code = main(["test", str(suite), "--junit", str(junit), "--scheduler", dask_cluster.scheduler.address])
    assert code == 1
    out = capsys.readouterr().out
    failed = [line for line in out.splitlines() if line.rstrip().endswith("FAIL")]
    assert len(failed) == 1 and "command-drop-tight" in failed[0] and "valve_state = FailSafe" in failed[0]
    assert "2 scenarios: 1 passed, 1 failed" in out
    root = ET.parse(junit).getroot()
    suites = {s.get("name"): s for s in root.iter("testsuite")}
    assert set(suites) == {"cranehil.command-drop", "cranehil.command-drop-tight"}
    assert root.get("failures") == "1" and root.get("errors") == "0"
    for ts in suites.values():   # a testcase per check (six) and the vacuity check's, passed ones too
        cases = ts.findall("testcase")
        assert ts.get("tests") == str(len(cases)) == "7" and cases[-1].get("name") == "without its faults"
        assert all({p.get("name") for p in c.iter("property")} >= {"measured", "limit", "unit"} for c in cases[:-1])
    assert root.get("tests") == "14"
    (failed,) = [c for c in root.iter("testcase") if c.find("failure") is not None]
    assert failed.get("classname") == "cranehil.command-drop-tight"
    assert failed.get("name").startswith("valve_state = FailSafe (extension)")
    message = failed.find("failure").get("message")
    assert "limit 0.05 s" in message
    props = {p.get("name"): p.get("value") for p in failed.iter("property")}
    measured = float(message.split("measured ")[1].split(" s")[0])
    assert float(props["limit"]) == 0.05 and props["unit"] == "s" and float(props["measured"]) == pytest.approx(
        measured, abs=5e-4)
    assert 0.1 <= measured <= 0.22   # the command time-out (0.1 s) plus up to a status cycle


@pytest.mark.slow
def test_json_and_a_passing_suite_is_exit_0(suite, capsys, dask_cluster):
    code = main(["test", str(suite / "a-drop.toml"), "--json", "--scheduler", dask_cluster.scheduler.address])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and result["passed"] == 1 and result["failed"] == 0
    (case,) = result["results"]
    assert case["passed"] and len(case["checks"]) == 6 and all(c["passed"] for c in case["checks"])


@pytest.mark.slow
def test_a_run_that_crashes_is_an_error_testcase(suite, tmp_path, dask_cluster):
    (suite / "b-tight.toml").write_text(DROP.replace('name = "command-drop"', 'name = "far"').replace(
        "x_m = 5.0", "x_m = 9.0").replace("shoulder_deg = 30.0", "shoulder_deg = 80.0"))
    # within reach, but not with the shoulder at 80°: the extension would start past its end, and the run raises
    junit = tmp_path / "suite.xml"
    assert main(["test", str(suite), "--junit", str(junit), "--scheduler", dask_cluster.scheduler.address]) == 1
    root = ET.parse(junit).getroot()
    assert root.get("errors") == "1" and "outside its range" in root.find(".//error").get("message")


@pytest.mark.slow
def test_a_case_that_checks_nothing_fails(tmp_path, dask_cluster):
    unchecked = DROP.split("[[expect]]")[0]   # the fault, no expectations, no bounds
    (tmp_path / "unchecked.toml").write_text(unchecked)
    junit = tmp_path / "suite.xml"
    assert main(["test", str(tmp_path / "unchecked.toml"), "--junit", str(junit),
                 "--scheduler", dask_cluster.scheduler.address]) == 1
    assert "nothing was checked" in ET.parse(junit).getroot().find(".//failure").get("message")
    assert junit.stat().st_mode & 0o044   # readable by others, as a file the umask makes


@pytest.mark.parametrize(("make", "named"), [
    (lambda d: (d / "bad.toml").write_text(DROP.replace('kind = "frame_drop"', 'kind = "frame_lost"')),
     "unknown fault 'frame_lost'"),
    (lambda d: None, "no such file or folder"),
    (lambda d: d.mkdir(), "no scenario files"),
    (lambda d: [(d / name).write_text(DROP) for name in ("a.toml", "b.toml")], "must be unique"),
])
def test_bad_input_is_exit_2_before_anything_runs_and_keeps_the_old_junit(tmp_path, capsys, make, named):
    target = tmp_path / "cases"
    if named not in ("no such file or folder", "no scenario files"):
        target.mkdir()
    make(target)
    junit = tmp_path / "suite.xml"
    junit.write_text("the last good report")
    assert main(["test", str(target), "--junit", str(junit)]) == 2
    assert named in capsys.readouterr().err
    assert junit.read_text() == "the last good report"


def test_a_junit_path_that_is_a_folder_is_refused(tmp_path, capsys):
    assert main(["test", str(SUITE_DIR / "command-drop.toml"), "--junit", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


@pytest.mark.slow
def test_a_failing_cases_recordings_are_kept_and_a_dm1_never_seen_names_what_was(suite, tmp_path, capsys,
                                                                                  dask_cluster):
    wrong = (suite / "b-tight.toml").read_text().replace("dm1_spn = 520192", "dm1_spn = 520001")
    assert "dm1_spn = 520001" in wrong
    (suite / "b-tight.toml").write_text(wrong)
    kept = tmp_path / "kept"
    assert main(["test", str(suite), "--keep-mcap", str(kept), "--json",
                 "--scheduler", dask_cluster.scheduler.address]) == 1
    results = {r["scenario"]: r for r in json.loads(capsys.readouterr().out)["results"]}
    assert "recordings" not in results["command-drop"]   # a passing case's files are gone
    assert sorted(p.name for p in kept.iterdir()) == ["command-drop-tight-without-faults.mcap",
                                                      "command-drop-tight.mcap"]
    assert results["command-drop-tight"]["recordings"] == [str(kept / "command-drop-tight.mcap"),
                                                           str(kept / "command-drop-tight-without-faults.mcap")]
    with open(kept / "command-drop-tight.mcap", "rb") as f:   # whole, with its fault, read by the official reader
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert {"/faults", "/machine/frames", "/machine/signals"} <= topics
    (never,) = [c for c in results["command-drop-tight"]["checks"] if c["check"].startswith("dm1_spn")]
    assert not never["passed"] and never["measured"] is None   # never happened (NaN, null in JSON)
    assert never["note"].startswith("DM1 carried instead: ") and "SPN 520192 FMI" in never["note"]   # the drop's
    assert main(["test", str(suite / "b-tight.toml"), "--no-vacuity-check",
                 "--scheduler", dask_cluster.scheduler.address]) == 1
    out = capsys.readouterr().out
    assert "(DM1 carried instead: SPN 520192" in out and "timed from that fault's start" in out
