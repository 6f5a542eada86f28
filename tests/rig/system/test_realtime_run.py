"""The same nodes paced by the wall clock instead of lockstep ticks."""

import pytest

from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario


@pytest.mark.slow
def test_realtime_run_follows_the_path_and_takes_real_time(tmp_path):
    scenario = load_scenario("rectangle", ["path.legs_m=[[0.05, 0.0]]", "path.pause_s=0.0", "lead_in_s=0.3",
                                           "settle_s=0.3"])
    result = run_scenario(scenario, RunOptions(out=tmp_path / "rt.mcap", realtime=True))
    assert result["wall_time_s"] >= scenario.duration_s - 0.02
    assert result["sim_time_s"] == pytest.approx(scenario.duration_s, abs=0.02)
    assert result["path_error_max_m"] < scenario.bounds["path_error_max_m"]
    assert result["path_error_rms_m"] < scenario.bounds["path_error_rms_m"]
    assert result["frames"]["machine"] > 100
    # how late its cycles were: counts that nest (later than 10 ms means a deadline passed unserved)
    late = [result[f"late_over_{ms}ms"] for ms in (1, 5, 10)]
    assert late[0] >= late[1] >= late[2] >= 0 and result["missed_cycles"] >= late[2]
    assert late[0] <= result["ticks"] and result["max_lateness_s"] >= result["p99_lateness_s"]
