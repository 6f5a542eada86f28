"""Flow calibration: the fit recovers a known curve from noisy points; on the emulated crane the whole procedure
recovers the plant's true characteristic within 2 % of rated flow, writes and commits it, verifies it; it refuses
to start near an end stop, and an abort blocks the valve and puts the original constants back."""

import json

import numpy as np
import pytest

from cranehil.cli import main
from cranehil.dbc.codec import bus_codecs
from cranehil.firmware_sim.parameters import FLOW_KEYS
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.model.flow_characteristic import DirectionCurve
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, emulated_crane, run_scenario
from cranehil.runtime.clock import TICK_S
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from cranehil.tools.flow_calibration import FlowCalibration
from cranehil.tools.flow_fit import deadband_hysteresis, fit_direction
from tests.refusal import refused
from tests.runtime.helpers import private_ports

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
CODECS = bus_codecs()


def test_the_fit_recovers_a_known_curve_from_noisy_points():
    rated = 4e-4
    true = DirectionCurve(0.16, (0.0, 0.4 * rated, 0.8 * rated, -0.2 * rated))
    rng = np.random.default_rng(7)
    s = np.concatenate([np.linspace(0.05, 1.0, 30), np.linspace(1.0, 0.05, 30)])
    q = np.array([true.flow(x) for x in s]) + rng.normal(0, 0.002 * rated, s.size)
    fit = fit_direction(s, q, rated)
    assert fit.curve.deadband == pytest.approx(0.16, abs=0.01)
    assert max(abs(fit.curve.flow(x) - true.flow(x)) for x in np.linspace(0, 1, 101)) < 0.01 * rated
    assert fit.residual_rms_m3s == pytest.approx(0.002 * rated, rel=0.5)
    q_hyst = q.copy()
    q_hyst[30:][s[30:] < 0.26] = 0.0   # closing: the flow stops already at 0.26
    assert deadband_hysteresis(s, q_hyst, rated) > 0.03


def run(joint, pose, **kwargs):
    nodes = emulated_crane(CRANE, CODECS, pose, 5)
    tool = FlowCalibration(CODECS, CRANE.joint(joint), **kwargs)
    runner = LocalRunner([*nodes, tool], private_ports(), TICK_S, clock_node=Node("RigClock", CODECS))
    runner.run_lockstep(600, lambda: tool.done and tool.idle)
    return tool, nodes[1 + CRANE.joint(joint).valve_number]


@pytest.mark.slow
def test_the_emulated_elbow_valve_is_recovered_within_2_percent_and_committed():
    tool, valve = run("elbow", {"slew": 0.0, "shoulder": 0.5, "elbow": -1.0, "extension": 4.0})
    assert tool.error is None and tool.report.committed
    true, found = CRANE.joint("elbow").flow, tool.report.characteristic
    rated = CRANE.joint("elbow").rated_flow_m3s
    for s in np.linspace(-1, 1, 201):
        assert abs(found.flow(s) - true.flow(s)) < 0.02 * rated, s
    assert [valve.params.values[k] for k in FLOW_KEYS] == pytest.approx(found.constants())
    assert all(abs(err) < 0.02 for _, err in tool.report.verify_errors) and len(tool.report.verify_errors) == 6


def test_it_refuses_to_start_near_an_end_stop_and_leaves_the_valve_alone():
    tool, valve = run("elbow", {"slew": 0.0, "shoulder": 0.5, "elbow": -2.75, "extension": 4.0})
    assert tool.error is not None and "within 10 % of its end stops" in str(tool.error)
    assert [valve.params.values[k] for k in FLOW_KEYS] == pytest.approx(CRANE.joint("elbow").flow.constants())
    assert tool._command == (0.0, 0)


def test_an_abort_mid_sweep_blocks_the_valve_and_restores_the_constants():
    # a wide margin trips as soon as the sweep has moved the shoulder a little
    pose = {"slew": 0.0, "shoulder": 0.55, "elbow": -1.0, "extension": 4.0}
    span = CRANE.joint("shoulder").maximum - CRANE.joint("shoulder").minimum
    margin = (0.55 - CRANE.joint("shoulder").minimum) / span - 0.005
    tool, valve = run("shoulder", pose, margin=min(margin, 0.49))
    assert tool.error is not None and not tool.report.committed
    assert [valve.params.values[k] for k in FLOW_KEYS] == pytest.approx(CRANE.joint("shoulder").flow.constants())
    assert valve.spool_reference == 0.0


@pytest.mark.slow
def test_the_command_without_a_bus_calibrates_an_emulated_valve(capsys):
    assert main(["calibrate", "flow", "--valve", "shoulder", "--no-write", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert not out["committed"] and set(out["constants"]) == set(FLOW_KEYS)
    assert 0.1 < out["constants"]["DeadbandExtend"] < 0.2


STEEP = ["--set", "plant.valves.extension.flow_scale=1.25", "--set", "plant.valves.extension.deadband_scale=1.25"]


def _rectangle(tmp_path, *overrides: str) -> dict:
    """The rectangle on the steep valve's crane with the controller's joint loops alone (no scheduled damping, no
    deflection compensation, whose corrections would share in what the flow characteristic is judged by)."""
    sets = [*STEEP[1::2], "gain_scheduling=false", "deflection_compensation=false", *overrides]
    return run_scenario(load_scenario("rectangle", sets), RunOptions(out=tmp_path / "r.mcap"))


@pytest.mark.slow
def test_a_steeper_extension_valve_is_found_stored_and_its_crane_drives_the_rectangle_as_a_true_one(tmp_path,
                                                                                                  capsys):
    """The extension spool gives 25 % more flow with a 25 % wider dead-band than its data sheet: calibrated on
    the scenario's crane, the store holds the steeper curve, and the rectangle driven with it turns and lags
    like the crane whose valve matches its data sheet; uncalibrated it does not. (Uncalibrated it still meets
    the rectangle's bounds: the joint loops close around the valve and absorb most of a wrong flow gain, so
    the heading and the tracking are where it shows.)"""
    store = tmp_path / "store"
    assert main(["calibrate", "flow", "--valve", "extension", "--scenario", "rectangle", *STEEP,
                 "--store", str(store), "--json"]) == 0
    found = json.loads(capsys.readouterr().out)["constants"]
    rated = CRANE.joint("extension").rated_flow_m3s
    full_stroke = sum(found[f"FlowCoefExtend{i}"] for i in range(4))
    assert full_stroke == pytest.approx(1.25 * rated, rel=0.04)   # the physical spool, not the data sheet
    stored = json.loads((store / "valve-extension.json").read_text())["params"]
    assert stored["DeadbandExtend"] == pytest.approx(found["DeadbandExtend"], rel=1e-6)   # as sent over the bus
    uncalibrated = _rectangle(tmp_path)
    calibrated = _rectangle(tmp_path, f"valve_store='{store}'")
    matched = _rectangle(tmp_path, "plant.valves.extension.flow_scale=1.0",
                         "plant.valves.extension.deadband_scale=1.0")
    assert all(calibrated["passed"].values())
    assert uncalibrated["heading_error_max_deg"] > 2 * calibrated["heading_error_max_deg"]
    assert uncalibrated["tracking_error_rms_m"] > 1.25 * calibrated["tracking_error_rms_m"]
    assert calibrated["heading_error_max_deg"] < 1.2 * matched["heading_error_max_deg"]
    assert calibrated["tracking_error_rms_m"] < 1.1 * matched["tracking_error_rms_m"]


def test_a_store_that_is_a_file_is_refused_before_the_calibration(tmp_path, capsys):
    store = tmp_path / "store"
    store.write_text("not a folder")
    err = refused(["calibrate", "flow", "--valve", "shoulder", "--store", str(store)], capsys)
    assert f"--store {store}: exists and is not a folder" in err
    assert store.read_text() == "not a folder" and [p.name for p in tmp_path.iterdir()] == ["store"]
