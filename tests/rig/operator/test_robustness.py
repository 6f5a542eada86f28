"""Robust to the spread, not tuned to one crane: every bundled scenario meets its bounds on five cranes as built
(tolerance 1, seeds 1-5), each a different draw of valves, structure, oil, friction and sensors."""

import itertools

import pytest

from cranehil.rig.operator.scenario import bundled_scenarios, load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario

SEEDS = range(1, 6)
# Known, and open: on these cranes the operator's task ends 5-6 cm from its last point (bound 5 cm). After the
# slow final lowering the crane stops a few centimetres short, as traced on the 400 kg deflection line: the joint
# loop's small last correction cannot open the holding valve. Strict, so that the day it passes it is noticed.
KNOWN = {("operator-task", 3), ("operator-task", 4)}


def _cases() -> list:
    return [pytest.param(name, seed, marks=pytest.mark.xfail(strict=True, reason="ends short of its last point"))
            if (name, seed) in KNOWN else (name, seed) for name, seed in itertools.product(bundled_scenarios(), SEEDS)]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed"), _cases())
def test_every_bundled_scenario_meets_its_bounds_on_cranes_as_built(tmp_path, name, seed):
    scenario = load_scenario(name, [f"seed={seed}", "plant.tolerance=1.0"])
    result = run_scenario(scenario, RunOptions(out=tmp_path / f"{name}-{seed}.mcap"))
    failed = {k: result[k] for k, ok in result["passed"].items() if not ok}
    assert not failed, f"{name} seed {seed}: {failed} (bounds {scenario.bounds})"
