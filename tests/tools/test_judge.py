"""`cranehil judge`: a recording judged after the fact gives the verdicts and metrics its run gave; a log without
the rig's truth channels (a real crane's) is judged on what it has, the rest reported as not judged."""

from __future__ import annotations

import json
import math

import can
import pytest

from cranehil.cli import main
from cranehil.rig.operator.bundled import SUITE_DIR
from cranehil.rig.recording.log_reader import LogFrames
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.judge import judge_recording

pytestmark = pytest.mark.slow
VALVE_SILENT = str(SUITE_DIR / "valve-silent.toml")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> dict:
    """valve-silent and rectangle, each run and recorded once: {name: (scenario, the run's result, file)}."""
    folder = tmp_path_factory.mktemp("judge")
    runs = {}
    for name in (VALVE_SILENT, "rectangle"):
        scenario = load_scenario(name, [])
        out = folder / f"{scenario.name}.mcap"
        runs[scenario.name] = (scenario, run_scenario(scenario, RunOptions(out=out)), out)
    return runs


class Done:
    """A command run in this process: its exit status and what it printed."""

    def __init__(self, capsys, *args: str):
        self.returncode = main(list(args))
        printed = capsys.readouterr()
        self.stdout, self.stderr = printed.out, printed.err


def _numbers(result: dict) -> dict[str, float]:
    return {k: v for k, v in result.items() if isinstance(v, float) and k.endswith(("_m", "_deg", "_j", "_max"))}


@pytest.mark.parametrize("name", ["valve-silent", "rectangle"])
def test_a_recording_is_judged_as_its_run_was(recorded, name):
    scenario, run, out = recorded[name]
    judged = judge_recording(out, scenario).as_dict()
    assert judged["passed"] == run["passed"] and judged["not_judged"] == []
    assert _numbers(run) and _numbers(judged) == _numbers(run)   # the same frames, the same code: exactly
    assert [v["measured"] for v in judged["expectations"]] == [v["measured"] for v in run.get("expectations", [])]


def test_a_failing_check_fails_when_judged_with_exit_1(recorded, tmp_path, capsys):
    _, _, out = recorded["rectangle"]
    done = Done(capsys, "judge", str(out), "rectangle", "--set", "bounds.path_error_max_m=0.001", "--json")
    result = json.loads(done.stdout)
    assert done.returncode == 1 and result["passed"]["path_error_max_m"] is False
    assert result["path_error_max_m"] > 0.001


def test_a_log_without_truth_is_judged_on_the_bus_alone(recorded, tmp_path, capsys):
    _, run, out = recorded["valve-silent"]
    blf = tmp_path / "machine.blf"
    assert Done(capsys, "export", str(out), "--bus", "machine", "--to", str(blf)).returncode == 0
    done = Done(capsys, "judge", str(blf), VALVE_SILENT, "--json")
    result = json.loads(done.stdout)
    assert done.returncode == 0 and result["truth"] is False
    assert result["passed"] == {k: v for k, v in run["passed"].items() if k.endswith(("controller_mode", "recovers"))}
    assert sorted(result["not_judged"]) == ["expect[1] motion_stops", "expect[2] path_deviation_max_m"]
    measured = {v["check"]: v["measured"] for v in result["expectations"]}
    ran = {v["check"]: v["measured"] for v in run["expectations"]}
    assert measured["controller_mode"] == pytest.approx(ran["controller_mode"])
    assert measured["motion_stops"] is None   # not measured: JSON null, never a pass
    text = Done(capsys, "judge", str(blf), VALVE_SILENT).stdout
    assert text.count("not judged (no truth in the log)") == 2


def test_a_log_where_nothing_can_be_judged_is_not_a_pass(recorded, tmp_path, capsys):
    _, _, out = recorded["rectangle"]
    log = tmp_path / "machine.log"
    assert Done(capsys, "export", str(out), "--bus", "machine", "--to", str(log)).returncode == 0
    done = Done(capsys, "judge", str(log), "rectangle")
    assert done.returncode == 1 and "nothing judged" in done.stderr


def test_bad_input_is_refused_naming_it(recorded, tmp_path, capsys):
    _, _, out = recorded["rectangle"]
    missing = Done(capsys, "judge", str(tmp_path / "none.mcap"))
    assert missing.returncode == 2 and "none.mcap: no such file" in missing.stderr
    blf = tmp_path / "x.blf"
    assert Done(capsys, "export", str(out), "--bus", "machine", "--to", str(blf)).returncode == 0
    unnamed = Done(capsys, "judge", str(blf))
    assert unnamed.returncode == 2 and "carries no scenario" in unnamed.stderr
    orphan = Done(capsys, "judge", str(out), "--set", "load_kg=1")
    assert orphan.returncode == 2 and "--set: give the SCENARIO" in orphan.stderr
    assert not math.isnan(json.loads(Done(capsys, "judge", str(out), "--json").stdout)["path_error_max_m"])


def test_a_log_on_another_clock_is_judged_from_its_first_frame(recorded, tmp_path):
    """A python-can writer's MCAP of the same frames stamped with the wall clock (as a real-time log on SocketCAN
    is): judged on the same ticks, to the same verdicts (not 1.7e11 empty ticks from the epoch)."""
    scenario, run, out = recorded["valve-silent"]
    wall = tmp_path / "wall-clock.mcap"
    writer = can.Logger(str(wall))
    for msg in LogFrames(out, heard=True):
        msg.timestamp += 1.7e9
        writer.on_message_received(msg)
    writer.stop()
    judged = judge_recording(wall, scenario)
    assert judged.ticks == run["ticks"] and judged.as_dict()["passed"] == run["passed"]
