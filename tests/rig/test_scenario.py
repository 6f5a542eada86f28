"""Bundled scenarios load, overrides apply, bad files fail naming the key; on the rig the thesis's paths with 0, 200
and 400 kg, the operator's task, the shoulder and elbow steps with and without gain scheduling and Villa Escusol's
Usewood test meet their bounds."""

import itertools
from pathlib import Path

import pytest

from cranehil.config import ConfigError
from cranehil.rig.operator.bundled import bundled_scenarios
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario


@pytest.mark.parametrize("name", bundled_scenarios())
def test_every_bundled_scenario_loads_with_bounds_and_a_path(name):
    s = load_scenario(name)
    assert s.segments and s.bounds
    if s.steps is None:
        assert {"path_error_rms_m", "path_error_max_m"} <= set(s.bounds)
    else:
        assert "residual_oscillation_max_m" in s.bounds
    assert s.duration_s > s.lead_in_s


def test_overrides_and_their_errors(tmp_path):
    s = load_scenario("line", ["path.speed_m_s=0.2", "load_kg=200", "seed=9"])
    assert (s.load_kg, s.seed) == (200.0, 9)
    assert s.segments[0].vx_m_s == pytest.approx(0.2)
    with pytest.raises(ConfigError, match="unknown key"):
        load_scenario("line", ["lode_kg=200"])
    with pytest.raises(ConfigError, match="must look like key=value"):
        load_scenario("line", ["load_kg"])
    with pytest.raises(ConfigError, match="no bundled scenario named 'nope'"):
        load_scenario("nope")
    bad = tmp_path / "bad.toml"
    bad.write_text((load_scenario("line").text).replace("speed_m_s = 0.1", "speed_m_s = 'fast'"))
    with pytest.raises(ConfigError, match=r"\[path\] key 'speed_m_s' must be float"):
        load_scenario(str(bad))
    with pytest.raises(ConfigError, match=r"legs_m entries must be \[dx, dy\] or \[dx, dy, speed_m_s\]"):
        load_scenario("line", ["path.legs_m=[[1.0, 0.0, 5.0]]"])
    with pytest.raises(ConfigError, match=r"\[steps\] key 'joint' must be"):
        load_scenario("shoulder-steps", ["steps.joint='wrist'"])


@pytest.mark.parametrize(("sets", "named"), [
    (["path.sped_m_s=0.5"], r"\[path\] unknown key\(s\): sped_m_s"),
    (["start.x=9"], r"\[start\] unknown key\(s\): x"),
    (["bounds.foo_m=1"], r"\[bounds\] unknown metric\(s\): foo_m"),
    (["bounds.path_error_max_m=-1"], r"'path_error_max_m' = -1.0 outside"),
    (["path.legs_m=[]"], "a path needs at least one leg"),
    # L1 + L2 at full extension = 10.2 m reach 10.09 m out at 1.5 m height: the first 2 cm step beyond it
    (["path.legs_m=[[20.0, 0.0, 1.0]]"], r"legs_m\[0\] leaves the reach of hmf680 at \(10\.(0[5-9]|10), 1.50\) m"),
    (["path.legs_m=[[1.0, 0.0], [0.0, 9.0]]"], r"legs_m\[1\] leaves the reach"),
    (["path.legs_m=[[inf, 0.0]]"], "legs_m entries must be"),
    (["path.legs_m=[[nan, 0.0]]"], "legs_m entries must be"),
    (["start.x_m=100"], r"\[start\] \(100.00, 1.50\) m is out of the reach of hmf680"),
    (["load_kg=nan"], "key 'load_kg' must be a finite number, got nan"),
    (["load_kg=inf"], "key 'load_kg' must be a finite number"),
    (["load_kg=501"], r"'load_kg' = 501 kg is above what hmf680 may lift: rated 400 kg, 500 kg in a static test"),
    (["seed=1.7"], r"key 'seed' must be a whole number in 0..4294967295, got 1.7"),
    (["seed=4294967296"], "key 'seed' must be a whole number"),
    (["seed=-1"], "key 'seed' must be a whole number"),
    (["controller.kp_per_s=nan"], r"line\.toml: \[controller\] key 'kp_per_s' is NaN"),
    (["shoulder_deg=200"], r"line\.toml: key 'shoulder_deg' = 200° is outside the shoulder's range on hmf680: "
                           r"-15° to 85°"),
    (["..=1"], r"override '\.\.=1': the key '\.\.' has an empty name in it"),
    (["path.=1"], r"override 'path\.=1': the key 'path\.' has an empty name in it"),
])
def test_bad_values_anywhere_are_refused_naming_the_key(sets, named):
    with pytest.raises(ConfigError, match=named):
        load_scenario("line", sets)


def test_the_limits_themselves_are_accepted():
    assert load_scenario("line", ["load_kg=500", "seed=4294967295"]).seed == 4294967295
    assert load_scenario("line", ["controller.kp_per_s_per_hz=inf"]).controller["kp_per_s_per_hz"] == float("inf")


def test_a_step_scenario_alternates_lever_steps_and_rests_around_its_legs():
    s = load_scenario("shoulder-steps")
    levers = [seg.lever for seg in s.segments if seg.lever is not None]
    assert levers[:4] == [(("shoulder", 40.0),), (("shoulder", 0.0),), (("shoulder", -40.0),), (("shoulder", 0.0),)]
    assert len(levers) == 12 and sum(seg.settling for seg in s.segments) == 6
    assert sum(1 for seg in s.segments if seg.lever is None and seg.vx_m_s > 0) == 2


@pytest.mark.slow
def test_triangle_meets_its_bounds(tmp_path):
    result = run_scenario(load_scenario("triangle"), RunOptions(out=tmp_path / "t.mcap"))
    assert all(result["passed"].values()), result


@pytest.mark.slow
@pytest.mark.parametrize(("name", "load"), list(itertools.product(("rectangle", "triangle"), (0, 200, 400))))
def test_the_thesis_paths_with_their_loads(tmp_path, name, load):
    """Münzer §7.2 ran both paths with 0, 200 and 400 kg; with gain scheduling on, every load within the empty
    path's bounds (2 cm RMS, 5 cm worst). With the thesis's elbow damping table the over-centre valve that lowers
    400 kg rings at 1.7 Hz and the triangle leaves its path by 7-9 cm."""
    result = run_scenario(load_scenario(name, [f"load_kg={load}", "gain_scheduling=true"]),
                          RunOptions(out=tmp_path / "p.mcap"))
    assert result["path_error_rms_m"] < 0.02 and result["path_error_max_m"] < 0.05, result
    assert result["end_error_m"] < 0.03, result


@pytest.mark.slow
def test_the_operator_task_meets_its_bounds(tmp_path):
    result = run_scenario(load_scenario("operator-task"), RunOptions(out=tmp_path / "o.mcap"))
    assert all(result["passed"].values()), result


@pytest.mark.slow
def test_usewood_step_reproduces_villa_escusols_steady_error(tmp_path):
    result = run_scenario(load_scenario("usewood-step"), RunOptions(out=tmp_path / "u.mcap"))
    assert all(result["passed"].values()), result
    assert result["end_error_m"] < 0.02


@pytest.mark.slow
def test_shoulder_steps_scheduled_damping_leaves_less_ringing_fully_extended(tmp_path):
    runs = {"on": ["gain_scheduling=true"], "off": ["gain_scheduling=false"],
            "fixed": ["gain_scheduling=false", "controller.kp_per_s_per_hz=inf"]}
    results = {k: run_scenario(load_scenario("shoulder-steps", sets), RunOptions(out=tmp_path / f"s-{k}.mcap"))
               for k, sets in runs.items()}
    assert all(results["on"]["passed"].values()), results["on"]
    on, off, fixed = (results[k]["residual_oscillations_m"] for k in ("on", "off", "fixed"))
    assert len(on) == len(off) == len(fixed) == 6   # up and down at three extensions
    # fully extended: the position gains that follow the natural frequency take out much of the ringing
    # (the stability check's low-frequency corners), and the scheduled damping, which keeps metering the small
    # flows that damp it once the lever is let go, most of what is left; and it helps at every extension
    assert max(off[4:]) < 0.8 * max(fixed[4:])
    assert max(on[4:]) < 0.3 * max(off[4:])
    assert all(a < 0.9 * b for a, b in zip(on, off, strict=True))


@pytest.mark.slow
def test_elbow_steps_scheduled_strain_damping_takes_out_most_of_the_ringing(tmp_path):
    """Münzer §3.4.2 (fig. 3.24): strain feedback damps the elbow in both directions. Undamped, the over-centre
    valve lowering at full extension rings (about 10 cm); the scheduled damping (tuned on this rig, see
    `gain_schedule.ELBOW`) leaves under 1 cm anywhere, under a fifth of the undamped ringing in all and less at
    every step. The thesis's own table left 2.1 cm at 4.5 m and 0.4x of the ringing in all."""
    sets = ['steps.joint="elbow"']
    on, off = (run_scenario(load_scenario("shoulder-steps", [*sets, f"gain_scheduling={flag}"]),
                            RunOptions(out=tmp_path / f"e-{flag}.mcap"))["residual_oscillations_m"]
               for flag in ("true", "false"))
    assert len(on) == len(off) == 6
    assert max(off) > 0.05
    assert max(on) < 0.01 and sum(on) < 0.2 * sum(off), (on, off)
    assert all(a < 0.7 * b for a, b in zip(on, off, strict=True)), (on, off)


@pytest.mark.slow
def test_the_metrics_bounds_may_name_are_those_runs_report(tmp_path):
    from cranehil.rig.operator.path_metrics import METRIC_KEYS

    short = ["path.legs_m=[[0.2, 0.0]]", "path.pause_s=0", "settle_s=0.5", "lead_in_s=0.5"]
    reported = set()
    for name, extra in (("rectangle", []), ("shoulder-steps", ["steps.rest_s=1.0", "steps.move_s=0.3"])):
        result = run_scenario(load_scenario(name, [*short, *extra]), RunOptions(out=tmp_path / f"{name}.mcap"))
        reported |= {k for k, v in result.items() if isinstance(v, int | float) and not isinstance(v, bool)
                     and k not in ("seed", "ticks", "sim_time_s", "wall_time_s")}
    assert reported == set(METRIC_KEYS)


def test_the_full_controller_is_the_default_where_the_crane_file_says_it_has_what_it_needs(tmp_path):
    """hmf680's [controller] table: gain scheduling and deflection compensation on unless a scenario turns them
    off; usewood has no damping schedule of its own, and a crane file without the table (as an older recording
    attaches) keeps both off, so its runs re-simulate as they ran."""
    from cranehil.model.crane import CRANE_DIR, crane_from_text
    line = load_scenario("line")
    assert line.gain_scheduling and line.deflection_compensation
    assert not load_scenario("line", ["gain_scheduling=false"]).gain_scheduling
    usewood = load_scenario("usewood-step")
    assert not usewood.gain_scheduling and not usewood.deflection_compensation
    text = (CRANE_DIR / "hmf680.toml").read_text()
    before = text.split("[controller]")[0] + text.split("deflection_compensation = true", 1)[1].split("\n", 1)[1]
    old = crane_from_text(before, "old.toml", "hmf680.toml")
    assert "[controller]" not in before and not old.damping_schedule and not old.deflection_compensation
    with pytest.raises(ConfigError, match=r"\[controller\].*unknown key\(s\): damping"):
        crane_from_text(text.replace("damping_schedule = true", "damping = true"), "bad.toml", "bad.toml")


def test_a_lever_program_plays_its_segments_first_with_every_joint_it_names(tmp_path):
    path = tmp_path / "levers.toml"
    path.write_text((Path(__file__).parents[1] / "tools" / "crane_fit" / "work-cycle.toml").read_text())
    s = load_scenario(str(path))
    assert s.segments[0].lever == (("shoulder", 40.0), ("extension", 25.0)) and s.segments[0].duration_s == 4.0
    assert s.segments[2].lever == () and s.segments[2].settling
    assert s.segments[-1].lever is None   # the path's hold comes after
    with pytest.raises(ConfigError, match=r"\[levers\[1\]\] unknown key\(s\): wrist"):
        load_scenario(str(path), ["levers=[{seconds=1, wrist=10}]"])
    with pytest.raises(ConfigError, match=r"levers\[1\].*'shoulder'"):
        load_scenario(str(path), ["levers=[{seconds=1, shoulder=150}]"])
