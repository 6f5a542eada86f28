"""Faults and expectations in a scenario: the bundled suite covers every kind, targets are normalised, and every
mistake is refused naming the table and key."""

import pytest

from cranehil.config import ConfigError
from cranehil.rig.faults.spec import KINDS
from cranehil.rig.operator.bundled import SUITE_DIR
from cranehil.rig.scenario import load_scenario


def _with(faults: str, expect: str = "[]") -> list[str]:
    return [f"faults={faults}", f"expect={expect}"]


def test_the_bundled_suite_covers_every_fault_kind_each_with_a_reaction_timed_from_it():
    scenarios = [load_scenario(str(p)) for p in sorted(SUITE_DIR.glob("*.toml"))]
    kinds = {f.kind for s in scenarios for f in s.faults}
    assert kinds == set(KINDS)
    for s in scenarios:
        assert all(any(e.after == f.index for e in s.expectations) for f in s.faults), s.name


def test_targets_are_normalised():
    s = load_scenario("line", _with('[{kind="sensor_stuck", target="ElbowAngle", at_s=1.0}, '
                                    '{kind="spool_stuck", target="Valve2", at_s=2.0, for_s=1.0}, '
                                    '{kind="sensor_offset", target="CylinderPressures_Elbow.PistonPressure", '
                                    'at_s=0.0, value=1e5}, {kind="valve_reset", target="extension", at_s=3.0}]'))
    stuck, spool, offset, reset = s.faults
    assert stuck.target == "ElbowAngle.ElbowAngle" and stuck.for_s is None and stuck.active(1e6)
    assert spool.target == "elbow" and spool.active(2.5) and not spool.active(3.0) and not spool.active(1.9)
    assert offset.target == "CylinderPressures_Elbow.PistonPressure"
    assert reset.target == "extension" and reset.end_s == pytest.approx(3.2)   # it lasts while it boots


@pytest.mark.parametrize(("faults", "message"), [
    ('[{kind="sensor_melt", target="ElbowAngle", at_s=1.0}]', r"faults\[0\]\] key 'kind': unknown fault 'sensor_melt'"),
    ('[{kind="sensor_stuck", target="ElbowAngle"}]', r"faults\[0\]\] missing key 'at_s'"),
    ('[{kind="sensor_stuck", target="ElbowAngle", at_s=1.0, rate_per_s=1.0}]', r"faults\[0\]\] unknown key\(s\): rate"),
    ('[{kind="sensor_stuck", target="Controller", at_s=1.0}]', r"key 'target': no DBC message 'Controller'"),
    ('[{kind="sensor_stuck", target="ControllerStatus.Mode", at_s=1.0}]', "is not measured by a sensor"),
    ('[{kind="sensor_stuck", target="CylinderPressures_Elbow", at_s=1.0}]', "has no measured signal"),
    ('[{kind="wire_break", target="ElbowAngle", at_s=1.0}]', "needs a valve's analog input"),
    ('[{kind="sensor_silent", target="ValveInputs_2", at_s=1.0}]', "is not a CAN sensor's message"),
    ('[{kind="frame_drop", target="NoSuchMessage", at_s=1.0}]', "needs a machine-bus message or node"),
    ('[{kind="frame_drop", target="Tick", at_s=1.0}]', "needs a machine-bus message or node"),
    ('[{kind="frame_drop", target="Valve2", at_s=1.0, probability=1.5}]', r"'probability' = 1.5 outside \[0.0, 1.0\]"),
    ('[{kind="frame_delay", target="Controller", at_s=1.0}]', "missing key 'delay_ms'"),
    ('[{kind="bus_off", target="Plant", at_s=1.0}]', "needs a node on the machine bus"),
    ('[{kind="spool_stuck", target="wrist", at_s=1.0}]', "needs a joint"),
    ('[{kind="hose_burst", target="slew", at_s=1.0}]', "needs a joint"),
    ('[{kind="hose_burst", target="elbow", at_s=1.0, chamber="C"}]', "'chamber' must be one of A, B"),
    ('[{kind="valve_reset", target="elbow", at_s=1.0, for_s=2.0}]', "a valve_reset happens at at_s"),
    ('[{kind="sensor_offset", target="ElbowAngle", at_s=1.0, value=inf}]', "'value' must be a finite number"),
    ('[{kind="pump_loss", at_s=-1.0}]', r"'at_s' = -1.0 outside"),
    ('{kind="pump_loss", at_s=1.0}', "must be list"),
    ('[{kind="pump_loss", target="pump", at_s=1.0}]', r"unknown key\(s\): target"),
    ('[{kind="pump_loss", at_s=1.0, for_s=0.0}]', r"'for_s' = 0.0 outside"),
    ('[{kind="load_drop", at_s=1.0, for_s=2.0}]', "a load_drop happens at at_s"),
    ('[{kind="frame_corrupt", target="Valve2", at_s=1.0, bits=1.5}]', "'bits' must be a whole number"),
    ('[{kind="pump_loss", at_s=99.0}]', r"faults\[0\]\] key 'at_s': after the run's end \(45.0 s\)"),
])
def test_a_bad_fault_is_refused_naming_its_key(faults, message):
    with pytest.raises(ConfigError, match=message):
        load_scenario("line", _with(faults))


@pytest.mark.parametrize(("expect", "message"), [
    ('[{after=1, controller_mode="Fault"}]', r"expect\[0\]\] key 'after' must index \[\[faults\]\] \(0..0\)"),
    ('[{after=0.5, controller_mode="Fault"}]', "key 'after' must index"),
    ('[{after=0}]', r"expect\[0\]\] names no check"),
    ('[{controller_mode="Broken"}]', "'controller_mode' must be one of Off, Manual"),
    ('[{valve_state="FailSafe"}]', "needs a 'target'"),
    ('[{valve_state="FailSafe", target="wrist"}]', "needs a joint"),
    ('[{dm1_spn=5.5}]', "must be an integer SPN"),
    ('[{motion_stops=false}]', "can only be true"),
    ('[{recovers=true, within=1.0}]', r"unknown key\(s\): within"),
    ('[{tool_excursion_max_m=-0.1}]', "outside"),
    ('[{recovers=true}]', "'recovers' needs 'after' a fault that ends"),
    ('[{after=0, recovers=true}]', "'recovers' needs 'after' a fault that ends"),
    ('[{controller_mode="Fault", target="elbow"}]', r"unknown key\(s\): target"),
    ('[{after=0, tool_excursion_min_m=0.0}]', "'tool_excursion_min_m' must be above 0 m"),
])
def test_a_bad_expectation_is_refused_naming_its_key(expect, message):
    with pytest.raises(ConfigError, match=message):
        load_scenario("line", _with('[{kind="pump_loss", at_s=1.0}]', expect))


@pytest.mark.parametrize("name", ["shoulder-steps", "manual-shoulder"])   # lever steps, and a hold
def test_a_deviation_from_the_path_needs_a_path_of_legs(name):
    with pytest.raises(ConfigError, match="path_deviation_max_m needs a path of legs"):
        load_scenario(name, _with('[{kind="pump_loss", at_s=1.0}]', '[{after=0, path_deviation_max_m=0.05}]'))
    assert load_scenario("line", _with('[{kind="pump_loss", at_s=1.0}]', '[{after=0, path_deviation_max_m=0.05}]'))


def test_several_checks_in_one_table_are_several_expectations():
    s = load_scenario("line", _with('[{kind="pump_loss", at_s=1.0, for_s=1.0}]',
                                    '[{after=0, within_s=0.5, controller_mode="Fault", dm1_spn=520195}]'))
    assert [(e.index, e.check, e.value) for e in s.expectations] == [(0, "controller_mode", "Fault"),
                                                                      (0, "dm1_spn", 520195)]


def test_a_scenario_with_faults_drops_the_default_leg_bound_but_keeps_its_own():
    assert "leg_shortfall_max" in load_scenario("line").bounds
    s = load_scenario("line", _with('[{kind="pump_loss", at_s=1.0}]'))
    assert "leg_shortfall_max" not in s.bounds and "path_error_max_m" in s.bounds
