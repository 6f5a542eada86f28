"""TOML configs fail with the file and the key named."""

import pytest

from cranehil.config import Config, ConfigError
from cranehil.model.crane import CRANE_DIR, load_crane


def write(tmp_path, text):
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


def test_missing_key_and_wrong_type_are_named(tmp_path):
    cfg = Config.load(write(tmp_path, "[a.b]\nx = 'text'\n"))
    with pytest.raises(ConfigError, match=r"c.toml: \[a.b\] missing key 'y'"):
        cfg.section("a").section("b").get("y", float)
    with pytest.raises(ConfigError, match=r"\[a.b\] key 'x' must be float"):
        cfg.section("a").section("b").number("x")


def test_invalid_toml_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        Config.load(write(tmp_path, "a = [1,"))
    with pytest.raises(ConfigError, match="cannot read"):
        Config.load(tmp_path / "absent.toml")


def test_incomplete_crane_file_names_the_key(tmp_path):
    text = (CRANE_DIR / "hmf680.toml").read_text().replace("bore_m = 0.14\n", "")
    with pytest.raises(ConfigError, match=r"\[joints.elbow.cylinder\] missing key 'bore_m'"):
        load_crane(write(tmp_path, text))


def test_bad_flow_curve_is_rejected(tmp_path):
    text = (CRANE_DIR / "hmf680.toml").read_text().replace(
        "flow_extend = [0.0, 0.35, 0.90, -0.25]\nflow_retract = [0.0, 0.40, 0.80, -0.20]\n\n[joints.elbow]",
        "flow_extend = [0.0, -0.35, 0.90, -0.25]\nflow_retract = [0.0, 0.40, 0.80, -0.20]\n\n[joints.elbow]")
    with pytest.raises(ConfigError, match=r"\[joints.shoulder.valve\] flow curve .* not increasing"):
        load_crane(write(tmp_path, text))
