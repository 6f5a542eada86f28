"""Crane parameter files: both bundled sets load; a bad or incomplete file fails at load naming the key."""

import math

import pytest

from cranehil.config import ConfigError
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.model.cylinder import CylinderGeometry
from cranehil.rig.plant.physics import load_physics

HMF = (CRANE_DIR / "hmf680.toml").read_text()
USEWOOD = (CRANE_DIR / "usewood.toml").read_text()


def test_both_bundled_sets_load_with_their_physics():
    for name in ("hmf680", "usewood"):
        crane = load_crane(CRANE_DIR / f"{name}.toml")
        assert crane.name == name
        load_physics(crane)
    assert math.isinf(load_crane(CRANE_DIR / "usewood.toml").pump_flow_m3s)


@pytest.mark.parametrize(("text", "old", "new", "message"), [
    (HMF, "bore_m = 0.16\n", "", r"\[joints\.shoulder\.cylinder\].*missing key 'bore_m'"),
    (HMF, 'kind = "pivot"', 'kind = "gear"', r"key 'kind' must be pivot, quadrangle, rotary or linear"),
    (HMF, "number = 1\n", 'number = 1\nkind = "orifice"\n', r"orifice valves need a constant-pressure \[pump\]"),
    (HMF, "min = -15.0", "min = 95.0", r"\[joints\.shoulder\] min must be below max"),
    (HMF, "flow_lpm = 30.0", 'flow_lpm = "thirty"', r"key 'flow_lpm' must be"),
    (USEWOOD, "l7_m = 0.855\n", "", r"\[joints\.elbow\.cylinder\].*missing key 'l7_m'"),
    (USEWOOD, "stroke_m = 0.0007\n\n[joints.elbow]", "\n[joints.elbow]", r"\[joints\.shoulder\.valve\].*'stroke_m'"),
    (USEWOOD, 'kind = "constant_pressure"', 'kind = "steam"', r"\[pump\] key 'kind' must be pump or constant_"),
])
def test_bad_crane_files_name_the_key(tmp_path, text, old, new, message):
    assert old in text
    path = tmp_path / "crane.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError, match=message):
        load_crane(path)


def test_physics_refuses_what_the_plant_cannot_do(tmp_path):
    path = tmp_path / "crane.toml"
    shoulder = '[joints.shoulder]\nunit = "deg"'
    path.write_text(USEWOOD.replace(shoulder, shoulder.replace("]", "]\nlocked = true")))
    with pytest.raises(ConfigError, match=r"\[joints\.shoulder\] only the slew and the extension can be locked"):
        load_physics(load_crane(path))
    path.write_text(HMF.replace('joints = ["shoulder", "elbow", "extension"]', 'joints = ["boom"]'))
    with pytest.raises(ConfigError, match=r"\[overcentre\] joints must be among"):
        load_physics(load_crane(path))


def test_quadrangle_gain_is_the_slope_of_its_length_and_changes_sign_at_the_toggle():
    spec = load_crane(CRANE_DIR / "usewood.toml").joint("elbow")
    g = spec.geometry
    assert g.kind == "quadrangle"
    for q in (spec.minimum, -1.5, spec.maximum):
        h = 1e-3
        assert g.gain(q) == pytest.approx((g.length(q + h) - g.length(q - h)) / (2 * h), rel=1e-4)
        assert g.gain(q) < 0  # extending the cylinder folds the outer boom down over the whole range
    assert CylinderGeometry("quadrangle", quadrangle=g.quadrangle).gain(math.radians(-150)) > 0  # past the toggle
