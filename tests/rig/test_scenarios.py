"""Bundled scenarios load, overrides apply, bad files fail naming the key; the triangle meets its bounds."""

import pytest

from cranehil.rig.assembly import RunOptions, run_scenario
from cranehil.rig.scenario import bundled_scenarios, load_scenario
from cranehil.runtime.config import ConfigError


@pytest.mark.parametrize("name", bundled_scenarios())
def test_every_bundled_scenario_loads_with_bounds_and_a_path(name):
    s = load_scenario(name)
    assert s.segments and s.bounds
    assert {"path_error_rms_m", "path_error_max_m"} <= set(s.bounds)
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


@pytest.mark.slow
def test_triangle_meets_its_bounds(tmp_path):
    result = run_scenario(load_scenario("triangle"), RunOptions(out=tmp_path / "t.mcap"))
    assert all(result["passed"].values()), result
