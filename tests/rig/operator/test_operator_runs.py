"""The operator on the rig: a stalled crane fails, the seeking operator reaches a flow-limited line's end where the
timed one falls short, `cranehil run --json` exits 1 when a bound fails, and out-and-back strokes do not creep."""

import json
import subprocess
import sys

import pytest

from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario


def _run(tmp_path, name: str, *overrides: str) -> dict:
    return run_scenario(load_scenario(name, list(overrides)), RunOptions(out=tmp_path / f"{name}.mcap"))


@pytest.mark.slow
def test_a_crane_that_stalls_fails_its_bounds(tmp_path):
    stalled = _run(tmp_path, "line", "path.legs_m=[[0.5, 0.0]]", "plant.valves.extension.flow_scale=0.01",
                   "plant.valves.elbow.flow_scale=0.01")
    assert stalled["leg_shortfall_max"] > 0.5 and not stalled["passed"]["leg_shortfall_max"]
    assert stalled["end_error_m"] > 0.2 and not stalled["passed"]["end_error_m"]


@pytest.mark.slow
def test_the_seeking_operator_reaches_the_flow_limited_end_where_the_timed_one_falls_short(tmp_path):
    timed = _run(tmp_path, "flow-limit", "operator='timed'")
    sought = _run(tmp_path, "flow-limit")
    assert timed["leg_shortfall_max"] > 0.3 and not all(timed["passed"].values())   # about half the line
    assert sought["leg_shortfall_max"] < 0.05 and sought["end_error_m"] < 0.03
    assert all(sought["passed"].values())
    assert sought["sim_time_s"] > 1.5 * timed["sim_time_s"]   # at about half the asked speed


@pytest.mark.slow
def test_run_json_exits_1_when_a_bound_fails(tmp_path):
    cmd = [sys.executable, "-m", "cranehil", "run", "line", "--json", "--out", str(tmp_path / "l.mcap"),
           "--set", "path.legs_m=[[0.3, 0.0]]", "--set", "settle_s=0.5"]
    ok = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    failing = subprocess.run([*cmd, "--set", "bounds.path_error_max_m=0.0001"], capture_output=True, text=True,
                             timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert failing.returncode == 1, failing.stderr
    assert json.loads(failing.stdout)["passed"]["path_error_max_m"] is False


@pytest.mark.slow
def test_ten_round_trips_on_the_line_come_back_to_the_start(tmp_path):
    """2 m out and back ten times on the as-built crane: the tool centre ends within 2 cm of where it began (a
    ramp that lost or gained stroke with the live ramp time ended 14 cm out)."""
    legs = ", ".join(["[2.0, 0.0], [-2.0, 0.0]"] * 10)
    result = _run(tmp_path, "line", f"path.legs_m=[{legs}]", "bounds.end_error_m=0.02")
    assert result["end_error_m"] < 0.02 and result["passed"]["end_error_m"]
    assert result["leg_shortfall_max"] < 0.02   # and every stroke was a whole one
