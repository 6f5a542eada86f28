"""What `cranehil run` prints: the features that were on, the as-built deviations read back against the
recording's own metadata, every metric with its unit and meaning (inf explained), and hints that hold: the
triangle with 400 kg fails its path bound without the scheduled damping and passes with it (Münzer §3.4.3)."""

import json
import re

import pytest
from mcap.reader import make_reader

from cranehil.cli import main
from cranehil.rig.operator.path_metrics import METRICS


def _run(capsys, tmp_path, *args: str) -> tuple[int, str]:
    code = main(["run", *args, "--out", str(tmp_path / "run.mcap")])
    return code, capsys.readouterr().out


def test_a_run_names_its_features_its_deviations_and_every_metric(tmp_path, capsys):
    code, out = _run(capsys, tmp_path, "rectangle", "--set", "deflection_compensation=false")
    assert code == 0   # the full controller by default (hmf680's [controller]), one feature turned off
    assert "controller: gain scheduling on, deflection compensation off, strategy ElbowExtension" in out
    with open(tmp_path / "run.mcap", "rb") as f:
        built = json.loads({m.name: m.metadata for m in make_reader(f).iter_metadata()}["run"]["as_built"])
    friction = 100 * (built["structure"]["friction_scale"] - 1.0)
    assert abs(friction) >= 5 and f"friction {friction:+.1f} %" in out   # the recorded truth, as the run says
    pump = 100 * (built["pump_flow_scale"] - 1.0)
    assert (f"pump flow {pump:+.1f} %" in out) == (abs(pump) >= 5)
    lines = {m.group(1): m.group(0) for m in re.finditer(r"^  (\w+) +\S+.*$", out, re.M)}
    measured = [k for k in METRICS if k in lines]
    assert {"path_error_rms_m", "tracking_error_max_m", "direction_error_max_deg", "pump_energy_j"} <= set(measured)
    assert all(METRICS[k][1] in lines[k] for k in measured)
    assert re.search(r"path_error_rms_m +[\d.]+ m +bound 0.02 +pass", lines["path_error_rms_m"])
    assert "valves: the data sheet's flow characteristic (no valve_store)" in out


def test_a_nominal_crane_and_an_unreached_heading_are_said_so(tmp_path, capsys):
    code, out = _run(capsys, tmp_path, "line", "--set", "plant.tolerance=0", "--set", "path.legs_m=[[0.02,0.0]]",
                     "--set", "lead_in_s=0.5", "--set", "settle_s=0.5")
    assert "crane as built (seed 1, tolerance 0): within 5 % of its data sheet everywhere" in out
    heading = next(line for line in out.splitlines() if line.startswith("  heading_error_max_deg"))
    assert " inf " in heading and "inf: a leg the tool centre never got 80 % along" in heading
    assert code == 1 and 'hint: a leg fell' in out and 'operator = "seek"' in out   # 2 cm in 0.2 s: short


@pytest.mark.slow
def test_the_heavy_triangle_passes_with_the_default_controller_and_the_hint_holds_without_its_damping(tmp_path,
                                                                                                   capsys):
    code, out = _run(capsys, tmp_path, "triangle", "--set", "load_kg=400")
    assert code == 0 and "gain scheduling on, deflection compensation on" in out and "hint:" not in out
    code, out = _run(capsys, tmp_path, "triangle", "--set", "load_kg=400", "--set", "gain_scheduling=false")
    assert code == 1 and "hint: with 400 kg the boom's lowest mode is slow" in out
    assert re.search(r"path_error_max_m +[\d.]+ m +bound 0.05 +FAIL", out)


def test_a_bound_on_a_metric_the_run_did_not_measure_is_shown_failed(tmp_path, capsys):
    code, out = _run(capsys, tmp_path, "line", "--set", "bounds.residual_oscillation_max_m=0.1", "--set",
                     "path.legs_m=[[0.1,0.0]]", "--set", "lead_in_s=0.5", "--set", "settle_s=0.5")
    line = next(x for x in out.splitlines() if x.startswith("  residual_oscillation_max_m"))
    assert code == 1 and " n/a " in line and "FAIL" in line and "not measured in this run" in line
