"""Robust to the spread, not tuned to one crane: every bundled scenario meets its bounds on five cranes as built
(tolerance 1, seeds 1-5), each a different draw of valves, structure, oil, friction and sensors, and each runs
differently from the others and from the data sheet's crane."""

import functools
import itertools

import pytest

from cranehil.rig.operator.bundled import bundled_scenarios
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario

SEEDS = range(1, 6)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """`runs(name, seed, tolerance)` → the scenario and its result, each run once per module (the bounds' tests
    and the spread's share them)."""
    out = tmp_path_factory.mktemp("robustness")

    @functools.cache
    def run(name: str, seed: int, tolerance: float = 1.0):
        scenario = load_scenario(name, [f"seed={seed}", f"plant.tolerance={tolerance}"])
        return scenario, run_scenario(scenario, RunOptions(out=out / f"{name}-{seed}-{tolerance:g}.mcap"))
    return run


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed"), list(itertools.product(bundled_scenarios(), SEEDS)))
def test_every_bundled_scenario_meets_its_bounds_on_cranes_as_built(runs, name, seed):
    scenario, result = runs(name, seed)
    failed = {k: result[k] for k, ok in result["passed"].items() if not ok}
    assert not failed, f"{name} seed {seed}: {failed} (bounds {scenario.bounds})"


def leaves(tree: dict, prefix: str = "") -> dict[str, float]:
    """A nested dict's numbers by their dotted path."""
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(leaves(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", bundled_scenarios())
def test_the_five_cranes_as_built_are_five_different_cranes(runs, name):
    """Every deviation (each valve's flow and dead-band, each sensor's offset and gain, pump, structure, oil,
    friction) is drawn differently for each of the five; and the spread reaches the plant: with the same seed
    (the same sensor noise) and the same options, the first crane as built runs it measurably differently from
    the data sheet's crane (its pump energy or its path error by more than 1 %)."""
    drawn = [leaves(runs(name, seed)[0].plant.as_dict()) for seed in SEEDS]
    assert drawn[0]["tolerance"] == 1.0
    for key in drawn[0].keys() - {"tolerance"}:
        assert len({d[key] for d in drawn}) == len(SEEDS), key
    built, nominal = runs(name, SEEDS[0])[1], runs(name, SEEDS[0], 0.0)[1]
    differ = {k: abs(built[k] - nominal[k]) / nominal[k] for k in ("pump_energy_j", "path_error_rms_m")}
    assert max(differ.values()) > 0.01, differ
