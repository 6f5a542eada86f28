"""A controller as a Python class in the controller's place (`controller_node = "package.module:Class"`): built as
cranehil's is, with the scenario's [controller] keys, it drives the crane; a class that is not there, not a node
or not named Controller is refused before the run."""

from __future__ import annotations

import pytest

from cranehil.config import ConfigError
from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from tests.tools.outside_controller import CASES

pytestmark = pytest.mark.slow
LEVERS = "controller_node='tests.rig.system.lever_controller:LeverController'"


def _excursion(*sets: str) -> float:
    scenario = load_scenario(str(CASES / "lever-steps.toml"), list(sets))
    result = run_scenario(scenario, RunOptions(record=False))
    return result["expectations"][0]["measured"]


def controller_status_frames(path) -> int:
    """How many ControllerStatus frames a recording holds: cranehil's controller sends one every 100 ms, the
    lever class none."""
    return sum(1 for _ in LogFrames(path, FrameFilter(messages={"ControllerStatus"})))


def test_a_class_named_by_the_scenario_drives_the_crane_with_its_keys(tmp_path):
    scenario = load_scenario(str(CASES / "lever-steps.toml"), [LEVERS])
    result = run_scenario(scenario, RunOptions(out=tmp_path / "class.mcap"))
    full = result["expectations"][0]["measured"]
    assert full > 0.3   # its levers moved the crane
    assert controller_status_frames(tmp_path / "class.mcap") == 0   # and it was the class, not cranehil's
    half = _excursion(LEVERS, "controller.lever_gain=0.5")
    assert 0.05 < half < 0.8 * full   # the [controller] key reached it: half the flow, a shorter move


@pytest.mark.parametrize(("ref", "why"), [
    ("tests.rig.system.lever_controller", "must name a class as package.module:Class"),
    ("tests.rig.system.nowhere:LeverController", "cannot import tests.rig.system.nowhere"),
    ("tests.rig.system.lever_controller:JOINTS", "has no Node subclass named JOINTS"),
])
def test_a_class_that_cannot_be_the_controller_is_refused_naming_the_key(ref, why):
    with pytest.raises(ConfigError, match=rf"key 'controller_node': '{ref}'.*{why}"):
        load_scenario("rectangle", [f"controller_node='{ref}'"])


def test_a_node_not_named_controller_is_refused():
    scenario = load_scenario("rectangle", ["controller_node='tests.rig.system.lever_controller:Misnamed'"])
    with pytest.raises(ConfigError, match=r"names its node 'MyController'; the controller's place needs"):
        run_scenario(scenario, RunOptions(record=False))


def test_a_controller_key_the_class_does_not_take_is_refused():
    refusal = r"'controller_node': .* does not take the \[controller\] keys \['kp_per_s'\]"
    with pytest.raises(ConfigError, match=refusal):
        load_scenario(str(CASES / "lever-steps.toml"), [LEVERS, "controller.kp_per_s=2"])
