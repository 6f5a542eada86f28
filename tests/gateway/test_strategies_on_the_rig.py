"""The redundancy strategies on the rig: every one follows a short path; manual shoulder holds the tool centre."""

import json

import pytest
from mcap.reader import make_reader

from cranehil.rig.operator.scenario import STRATEGIES, load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario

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
    with open(result["mcap"], "rb") as f:
        joints = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/rig/PlantJoints"])]
    assert joints[-1]["ShoulderAngle"] - joints[0]["ShoulderAngle"] > 0.15  # the shoulder really moved


@pytest.mark.slow
def test_twice_the_pump_flow_is_shared_and_the_direction_kept(tmp_path):
    result = run_scenario(load_scenario("flow-limit"), RunOptions(out=tmp_path / "f.mcap"))
    assert all(result["passed"].values()), result
    with open(result["mcap"], "rb") as f:
        reader = make_reader(f)
        factors = [json.loads(m.data)["FlowSharingFactor"]
                   for _, _, m in reader.iter_messages(topics=["/machine/ControllerStatus"])]
    assert 0.4 < min(factors) < 0.7  # about half of what was asked could be given


@pytest.mark.slow
def test_valves_in_the_joint_velocity_program_get_rates_and_close_their_own_loops(tmp_path):
    result = run_scenario(load_scenario("rectangle", [*SHORT, "valve_program='JointVelocity'"]),
                          RunOptions(out=tmp_path / "jv.mcap"))
    assert result["path_error_max_m"] < 0.05 and result["path_error_rms_m"] < 0.02, result
    with open(result["mcap"], "rb") as f:
        summary = make_reader(f).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts.get("/machine/AuxValveCommand_2", 0) <= 1  # a block command before the settings arrive
    assert counts["/machine/JointVelocityReference_2"] > 40 * result["sim_time_s"]
