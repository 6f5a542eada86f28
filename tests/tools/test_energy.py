"""The energy comparison: eight runs per strategy (four paths, both ways), costed by the load-sensing pump energy."""

import json

import pytest

from cranehil.cli import main
from cranehil.rig.scenario import load_scenario
from cranehil.tools.energy import PATHS, START_M, Run, ranking, runs


def test_eight_runs_per_strategy_and_the_reverse_run_comes_back_along_the_same_legs():
    plan = runs(("ElbowExtension", "MinForce"))
    assert len(plan) == 16 and {r.name for r in plan} == {f"{p}{d}" for p in PATHS for d in "+-"}
    forward = load_scenario("line", Run("MinForce", "D", False).overrides())
    back = load_scenario("line", Run("MinForce", "D", True).overrides())
    assert forward.waypoints[0] == pytest.approx(START_M)
    for a, b in zip(back.waypoints, reversed(forward.waypoints), strict=True):
        assert a == pytest.approx(b)
    assert back.strategy == forward.strategy == 4


def test_ranking_is_by_total_energy():
    table = {"a": {"x": (5.0, 0.0), "y": (5.0, 0.0)}, "b": {"x": (1.0, 0.0), "y": (2.0, 0.0)}}
    assert ranking(table) == [("b", 3.0), ("a", 10.0)]


@pytest.mark.slow
def test_the_command_costs_each_run_and_ranks_the_strategies(capsys):
    assert main(["energy", "--strategy", "ElbowExtension", "--strategy", "MinNormJoint", "--path", "B",
                 "--workers", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["runs"]) == {"ElbowExtension", "MinNormJoint"}
    for rows in out["runs"].values():
        assert set(rows) == {"B+", "B-"}
        for row in rows.values():
            assert 5e3 < row["energy_j"] < 1e5 and row["path_error_rms_m"] < 0.03   # 2 m lift: ~20 kJ
    energies = [r["energy_j"] for r in out["ranking"]]
    assert energies == sorted(energies) and out["ranking"][0]["thesis_j"] > 8e5


THESIS_ORDER_MISSED = ("on these paths and start poses elbow+extension comes 3rd (the telescope costs most: ~65 bar "
                       "retracting it at speed), and 3rd too under the thesis's own energy model (ideal valves, "
                       "infinite pilot ratio); its paths and starts (fig. 6.4, chosen to make the shoulder move) are "
                       "not given")


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError, reason=THESIS_ORDER_MISSED)
def test_elbow_and_extension_is_the_cheapest_strategy_as_in_the_thesis(capsys):
    """Münzer §6.4: elbow+extension 878 kJ, then minimum norm in joint space, in actuator space, minimum force."""
    assert main(["energy", "--workers", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ranking"][0]["strategy"] == "ElbowExtension"
