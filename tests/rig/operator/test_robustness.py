"""Robust to the spread, not tuned to one crane: every bundled scenario meets its bounds on five cranes as built
(tolerance 1, seeds 1-5), each a different draw of valves, structure, oil, friction and sensors."""

import itertools

import pytest

from cranehil.rig.operator.bundled import bundled_scenarios
from cranehil.rig.operator.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario

SEEDS = range(1, 6)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed"), list(itertools.product(bundled_scenarios(), SEEDS)))
def test_every_bundled_scenario_meets_its_bounds_on_cranes_as_built(tmp_path, name, seed):
    scenario = load_scenario(name, [f"seed={seed}", "plant.tolerance=1.0"])
    result = run_scenario(scenario, RunOptions(out=tmp_path / f"{name}-{seed}.mcap"))
    failed = {k: result[k] for k, ok in result["passed"].items() if not ok}
    assert not failed, f"{name} seed {seed}: {failed} (bounds {scenario.bounds})"
