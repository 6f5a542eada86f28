"""The envelope check: error box, corner and Kharitonov verdicts, the command line, and its prediction
held against the nonlinear rig."""

import json
import math

import numpy as np
import pytest

from cranehil import cli
from cranehil.gateway.joint_loop import KI_PER_S2, KP_PER_S, KP_PER_S_PER_HZ
from cranehil.model.crane import load_crane
from cranehil.rig.scenario import scenario_from_text
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.coupled_model import Gains
from cranehil.tools.stability import check_point, error_levels
from tests.rig.recording.recorded import decoded

SMALL = ["--shoulder-deg=20,80", "--elbow-deg=-20,-65", "--extension-m=4.5,7", "--load-kg=200,400"]


@pytest.fixture(scope="module")
def crane():
    return load_crane("hmf680")


def test_error_levels_are_the_thesis_ratios():
    assert error_levels(0.2) == pytest.approx((1 / 1.2, 1.0, 1.25))
    with pytest.raises(ValueError, match="estimation error"):
        error_levels(1.0)


def _point(shoulder, elbow, extension, load):
    return {"shoulder_deg": shoulder, "elbow_deg": elbow, "extension_m": extension, "load_kg": load}


def test_robust_points_are_stable_at_every_corner_and_the_box_grows_the_worst_corner(crane):
    valve, gains = crane.valve_dynamics, Gains(0.5, 0.1, None)
    narrow = check_point(crane, gains, valve, _point(20, -65, 4.5, 200), True, 0.02)
    wide = check_point(crane, gains, valve, _point(20, -65, 4.5, 200), True, 0.2)
    assert narrow.robust and narrow.corner_degree < 0 and narrow.nominal_degree < 0
    assert wide.nominal_degree == pytest.approx(narrow.nominal_degree)
    assert wide.corner_degree > narrow.corner_degree
    assert wide.kharitonov_degree > narrow.kharitonov_degree   # conservative: the wide box is not proven
    assert len(wide.worst_corner) == 5 and all(v != 1.0 for v in wide.worst_corner)


def test_the_command_reports_the_unstable_corner_of_fixed_gains_and_fails(capsys):
    assert cli.main(["stability", *SMALL, "--kp-per-hz", "inf"]) == 1
    out = capsys.readouterr().out
    assert "shoulder 80°, elbow -20°, 7.0 m, 400 kg" in out
    assert "points with an unstable corner" in out
    assert cli.main(["stability", *SMALL]) == 0   # the controller's rule: kp follows the natural frequency
    assert "no corner of the error box is unstable" in capsys.readouterr().out


def test_the_frequency_rule_passes_where_fixed_gains_do_not(capsys):
    grid = ["--shoulder-deg=80", "--elbow-deg=-20", "--extension-m=7", "--load-kg=400", "--no-damping", "--json"]
    assert cli.main(["stability", *grid, "--kp-per-hz", "inf"]) == 1
    fixed = json.loads(capsys.readouterr().out)
    assert cli.main(["stability", *grid]) == 0
    scheduled = json.loads(capsys.readouterr().out)
    assert len(fixed) == len(scheduled) == 2
    assert all(f["nominal_degree"] > 0 > s["corner_degree"] for f, s in zip(fixed, scheduled, strict=True))


def test_bad_input_is_named(capsys):
    with pytest.raises(SystemExit, match="estimation-error"):
        cli.main(["stability", "--estimation-error", "1.5"])
    with pytest.raises(SystemExit, match=r"usewood.*orifice"):
        cli.main(["stability", "--crane", "usewood", *SMALL])


HOLD = """
name = "hold"
description = "hold the tool still at one pose"
crane = "hmf680"
seed = 3
shoulder_deg = {shoulder}
load_kg = {load}
lead_in_s = 1.0
settle_s = 18.0
gain_scheduling = false           # the model's loops, without the valves' damping (which would hide the swing)
deflection_compensation = false
[start]
x_m = {x}
y_m = {y}
[path]
speed_m_s = 0.1
pause_s = 1.0
legs_m = [[0.2, 0.0], [-0.2, 0.0]]
[bounds]
end_error_m = 1.0
[controller]
kp_per_s_per_hz = {per_hz}
[plant]
tolerance = 0.0   # the model's prediction, checked on the crane the model describes
"""


def _elbow_swing(tmp_path, shoulder, elbow, extension, load, per_hz):
    """Peak-to-peak elbow angle (rad) just after the short path and late in the hold, on the nonlinear rig."""
    a, b = math.radians(shoulder), math.radians(elbow)
    x, y = 3.2 * math.cos(a) + extension * math.cos(a + b), 3.2 * math.sin(a) + extension * math.sin(a + b)
    text = HOLD.format(shoulder=shoulder, load=load, x=x, y=y, per_hz=per_hz)
    out = tmp_path / f"hold{shoulder}-{per_hz}.mcap"
    run_scenario(scenario_from_text(text, "hold.toml"), RunOptions(out=out))
    samples = [(t * 1e-9, values["ElbowAngle"]) for t, values in decoded(out, "/rig/PlantJoints")]
    t, e = np.array(samples).T
    return np.ptp(e[(t > 6) & (t < 8)]), np.ptp(e[t > 18])


@pytest.mark.slow
def test_the_rig_swings_where_the_model_predicts_instability_and_settles_with_the_frequency_rule(tmp_path, crane):
    """80°, -20°, 7 m, 400 kg: fixed gains ring up into a limit cycle; kp following the frequency settles."""
    pose = _point(80, -20, 7.0, 400)
    fixed, scheduled = Gains(KP_PER_S, KI_PER_S2, None), Gains(KP_PER_S, KI_PER_S2, None, KP_PER_S_PER_HZ)
    assert check_point(crane, fixed, crane.valve_dynamics, pose, True, 0.0).nominal_degree > 0.1
    assert check_point(crane, scheduled, crane.valve_dynamics, pose, True, 0.0).nominal_degree < -0.05
    early, late = _elbow_swing(tmp_path, 80, -20, 6.99, 400, "inf")   # the start solves to just inside 7 m
    assert late > 2.5 * early and late > 0.2   # a limit cycle of ±10° on the elbow
    _, late_rule = _elbow_swing(tmp_path, 80, -20, 6.99, 400, KP_PER_S_PER_HZ)
    assert late_rule < 0.05 * late and late_rule < 0.02   # left: ~0.6° from the valve's dead zone
