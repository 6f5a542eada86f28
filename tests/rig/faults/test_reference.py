"""The fault reference (`cranehil test --kinds`, the README's section): made from the spec, so the README holds
exactly it; every key has a unit and a meaning and its name agrees with its unit; "the signal's unit" is the DBC
signal's SI unit (read with stock cantools); a key left out of a scenario gets the default the reference states;
every check is there, with what it is timed from."""

import math
import re
from pathlib import Path

import cantools
import pytest

from cranehil.cli import main
from cranehil.rig.faults import reference
from cranehil.rig.faults.spec import CHECK_REFERENCE, CHECKS, KINDS, SIGNAL_UNIT
from cranehil.rig.scenario import load_scenario

ROOT = Path(__file__).parents[3]
TARGET_OF = {"signal": "ElbowAngle", "analog": "ValveInputs_2.AnalogInput2", "sensor_message": "SlewAngle",
             "valve": "elbow", "joint": "elbow", "message": "AuxValveCommand_2",
             "message_or_node": "AuxValveCommand_2", "node": "Controller", "none": None}


def test_the_readme_holds_the_reference_as_the_spec_makes_it():
    readme = (ROOT / "README.md").read_text()
    start, end = readme.index(reference.BEGIN), readme.index(reference.END) + len(reference.END)
    assert readme[start:end] == reference.markdown()


@pytest.mark.parametrize("kind", KINDS)
def test_every_key_has_a_unit_and_a_meaning_its_name_agrees_with(kind):
    assert KINDS[kind].meaning
    for key, p in KINDS[kind].params.items():
        assert p.unit and p.meaning, (kind, key)
        by_name = {"_ms": "ms", "_mm": "mm", "_s": "s"}
        suffix = next((s for s in by_name if key.endswith(s) and not key.endswith("per_s")), None)
        if key.endswith("per_s"):
            assert p.unit.endswith(("per s", "/s")), (kind, key, p.unit)
        elif suffix:
            assert p.unit == by_name[suffix], (kind, key, p.unit)
        elif key in ("probability", "flow_scale"):
            assert p.unit == "1" and (p.minimum, p.maximum) == (0.0, 1.0)


def test_the_signals_unit_is_the_dbc_signals_own_si_unit():
    db = cantools.database.load_file(ROOT / "dbc" / "crane.dbc")
    sensors = ("SlewAngle", "ShoulderAngle", "ElbowAngle", "ExtensionLength", "BeamStrain", "CylinderPressures_Elbow")
    units = {s.unit for name in sensors for s in db.get_message_by_name(name).signals
             if s.name not in ("SensorStatus", "Counter", "Checksum")}
    assert units == {"rad", "m", "um/m", "Pa"}
    assert "rad/s for an angle" in KINDS["sensor_drift"].params["rate_per_s"].meaning
    assert KINDS["sensor_drift"].params["rate_per_s"].unit == f"{SIGNAL_UNIT} per s"


def _documented_defaults(kind: str) -> dict[str, str]:
    row = next(line for line in reference.markdown().splitlines() if line.startswith(f"| `{kind}` |"))
    return {key: facts.group(1) for key, facts in
            ((m.group(1), re.search(r"default ([^,)]+)", m.group(2))) for m in re.finditer(r"`(\w+)` \(([^)]*)\)", row))
            if facts}


@pytest.mark.parametrize("kind", [k for k, spec in KINDS.items() if spec.params])
def test_a_key_left_out_gets_the_default_the_reference_states(kind):
    spec = KINDS[kind]
    required = {k: 1.0 for k, p in spec.params.items() if p.default is None}
    target = TARGET_OF[spec.target]
    table = ", ".join([f'kind="{kind}"', "at_s=1.0", *([f'target="{target}"'] if target else []),
                       *(f"{k}={v}" for k, v in required.items())])
    (fault,) = load_scenario("line", [f"faults=[{{{table}}}]", "expect=[]"]).faults
    documented = _documented_defaults(kind)
    assert set(documented) == {k for k, p in spec.params.items() if p.default is not None
                               and not (isinstance(p.default, float) and math.isnan(p.default))}
    for key, text in documented.items():
        value = fault.params[key]
        assert (float(text) == value) if isinstance(value, float) else (text == value), (kind, key)


def test_every_check_is_there_and_the_kinds_command_prints_kinds_and_checks(capsys):
    assert list(CHECK_REFERENCE) == list(CHECKS)
    assert CHECK_REFERENCE["recovers"][1].startswith("the fault's end")   # as verdicts.py times it
    assert main(["test", "--kinds"]) == 0
    out = capsys.readouterr().out
    assert all(f"  {k}: " in out for k in KINDS) and all(f"  {c} = " in out for c in CHECKS)
    assert "`" not in out and max(map(len, out.splitlines())) <= 110
