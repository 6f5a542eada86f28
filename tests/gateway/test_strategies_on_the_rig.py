"""The redundancy strategies on the rig: every one follows a short path; manual shoulder holds the tool centre."""


import pytest

from cranehil.rig.scenario import STRATEGIES, load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from tests.rig.recording.recorded import decoded

SHORT = ["path.legs_m=[[0.4, 0.0], [0.0, 0.3]]", "path.pause_s=1.0", "settle_s=1.0"]


@pytest.mark.slow
@pytest.mark.parametrize("strategy", [s for s in STRATEGIES if s != "ManualShoulder"])
def test_each_strategy_follows_the_path(tmp_path, strategy):
    result = run_scenario(load_scenario("rectangle", [*SHORT, f"strategy='{strategy}'"]),
                          RunOptions(out=tmp_path / "s.mcap"))
    assert result["path_error_max_m"] < 0.05 and result["path_error_rms_m"] < 0.02, result


@pytest.mark.slow
def test_manual_shoulder_keeps_the_tool_centre_in_a_10_cm_square_while_the_shoulder_moves(tmp_path):
    result = run_scenario(load_scenario("manual-shoulder"), RunOptions(out=tmp_path / "m.mcap"))
    assert all(result["passed"].values()), result
    joints = [values for _, values in decoded(result["mcap"], "/rig/PlantJoints")]
    assert joints[-1]["ShoulderAngle"] - joints[0]["ShoulderAngle"] > 0.15  # the shoulder really moved


@pytest.mark.slow
def test_twice_the_pump_flow_is_shared_and_the_direction_kept(tmp_path):
    """Münzer app. E: at about twice the pump's flow one factor scales every joint, so the heading stays within
    2° where the pump's own saturation (the least loaded section takes the oil) turns it by far more."""
    shared = run_scenario(load_scenario("flow-limit"), RunOptions(out=tmp_path / "f.mcap"))
    unshared = run_scenario(load_scenario("flow-limit", ["controller.flow_sharing=false"]),
                            RunOptions(out=tmp_path / "u.mcap"))
    assert all(shared["passed"].values()), shared
    assert shared["heading_error_max_deg"] <= 2.0
    assert unshared["heading_error_max_deg"] > 5 * shared["heading_error_max_deg"]
    assert unshared["path_error_max_m"] > 5 * shared["path_error_max_m"]
    factors = [values["FlowSharingFactor"] for _, values in decoded(shared["mcap"], "/machine/ControllerStatus")]
    under_way = sorted(k for k in factors if k < 1.0)
    assert 0.4 < under_way[len(under_way) // 2] < 0.7  # about half of what was asked could be given


@pytest.mark.slow
def test_valves_in_the_joint_velocity_program_get_rates_and_close_their_own_loops(tmp_path):
    result = run_scenario(load_scenario("rectangle", [*SHORT, "valve_program='JointVelocity'"]),
                          RunOptions(out=tmp_path / "jv.mcap"))
    assert result["path_error_max_m"] < 0.05 and result["path_error_rms_m"] < 0.02, result
    counts = {name: len(decoded(result["mcap"], f"/machine/{name}"))
              for name in ("AuxValveCommand_2", "JointVelocityReference_2")}
    assert counts["AuxValveCommand_2"] <= 1  # a block command before the settings arrive
    assert counts["JointVelocityReference_2"] > 40 * result["sim_time_s"]
