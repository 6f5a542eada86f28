"""Re-simulation: a recording reproduces frame for frame, a changed gain is caught and named, stored logs
re-run on every change, and bad input is refused by name."""

import json
import shutil
from pathlib import Path

import can
import pytest
from mcap.reader import make_reader

from cranehil import cli
from cranehil.dbc.codec import machine_codec
from cranehil.firmware_sim.param_store import ParamStore
from cranehil.firmware_sim.parameters import factory_defaults
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.rig.recording.log_reader import LogError
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.recorded_run import recorded_scenario
from cranehil.tools.resim import ResimError, controller_options, diff_frames, resimulate
from tests.refusal import refused

FIXTURES = sorted((Path(__file__).parent / "fixtures").glob("*.mcap"))
SHORT = ["path.legs_m=[[0.3, 0.0]]", "lead_in_s=0.5", "settle_s=0.5"]


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("resim") / "line.mcap"
    run_scenario(load_scenario("line", SHORT), RunOptions(out=out))
    return out


@pytest.mark.parametrize("mode", ["plant", "sensors"])
def test_an_unchanged_controller_reproduces_the_recording_exactly(recording, mode):
    result = resimulate(recording, mode)
    assert result.passed and not result.counts
    assert all(d.max_abs == 0.0 for d in result.signals)
    compared = {d.message for d in result.signals}
    assert {"AuxValveCommand_0", "AuxValveCommand_1", "ControllerStatus"} <= compared
    if mode == "plant":   # the plant's sensors and the valves' answers are compared too
        assert {"ShoulderAngle", "BeamStrain", "ValveStatus_1"} <= compared
    assert max(d.compared for d in result.signals) >= 200


@pytest.mark.parametrize("mode", ["plant", "sensors"])
def test_a_changed_position_gain_is_caught_and_named(recording, mode):
    result = resimulate(recording, mode, {"kp_per_s": 2.0})
    assert not result.passed
    moved = {(d.message, d.signal) for d in result.signals if d.exceeded}
    assert ("AuxValveCommand_1", "PortFlowCommandExt") in moved
    assert all(0.0 < d.at_s < result.duration_s for d in result.signals if d.exceeded)


def test_a_tolerance_can_absorb_a_small_change(recording):
    loose = {f"AuxValveCommand_{i}.{s}": 100.0 for i in range(4)
             for s in ("PortFlowCommandExt", "PortFlowCommand", "ValveState")}
    result = resimulate(recording, "sensors", {"kp_per_s": 1.55}, loose)
    assert result.passed
    assert any(d.max_abs > 0 for d in result.signals)


@pytest.mark.parametrize("fixture", FIXTURES, ids=lambda p: p.stem)
@pytest.mark.parametrize("mode", ["plant", "sensors"])
def test_stored_logs_still_reproduce(fixture, mode):
    """Regression: if this fails, the change altered behaviour; see fixtures/README.md."""
    result = resimulate(fixture, mode)
    worst = sorted((d for d in result.signals if d.exceeded), key=lambda d: -d.max_abs)[:5]
    assert result.passed, f"{fixture.name} ({mode}): {worst} {result.counts}"


def test_fixtures_are_there():
    assert len(FIXTURES) >= 2


def _frame(codec, t, value):
    spec = codec.message("ShoulderAngle")
    data = codec.encode("ShoulderAngle", {"ShoulderAngle": value, "SensorStatus": 0, "Counter": 0})
    return t, can.Message(timestamp=t, arbitration_id=codec.arbitration_id(spec, 0x81), is_extended_id=True,
                          data=data)


def test_the_diff_counts_missing_frames_and_takes_per_signal_tolerances():
    codec = machine_codec()
    recorded = [_frame(codec, 0.01 * k, 0.1 * k) for k in range(1, 6)]
    resim = [_frame(codec, 0.01 * k, 0.1 * k + (0.01 if k == 3 else 0.0)) for k in range(1, 5)]
    signals, counts = diff_frames(recorded, resim, codec)
    angle = next(d for d in signals if d.signal == "ShoulderAngle")
    assert angle.exceeded and angle.at_s == pytest.approx(0.03) and angle.compared == 4
    assert [(c.message, c.recorded, c.resimulated) for c in counts] == [("ShoulderAngle", 5, 4)]
    signals, _ = diff_frames(recorded, resim, codec, {"ShoulderAngle.ShoulderAngle": 0.02})
    assert not next(d for d in signals if d.signal == "ShoulderAngle").exceeded


def test_bad_input_is_refused_by_name(tmp_path, recording):
    with pytest.raises(ResimError, match="kp_per_s"):
        controller_options(["kp=2"])
    with pytest.raises(ResimError, match="not a number"):
        controller_options(["kp_per_s=fast"])
    with pytest.raises(LogError, match="no such file"):
        resimulate(tmp_path / "missing.mcap")
    bare = tmp_path / "bare.mcap"   # raw frames only, as can_logger writes them: no scenario attached
    with can.Logger(str(bare)) as writer:
        for _, msg in [_frame(machine_codec(), 0.01 * k, 0.1) for k in range(1, 4)]:
            writer(msg)
    with pytest.raises(ResimError, match="no scenario attached"):
        resimulate(bare, "plant")
    alone = resimulate(bare, "sensors")   # the controller runs on it, and sends what nobody recorded
    assert not alone.passed and alone.counts and all(c.recorded == 0 < c.resimulated for c in alone.counts)


def test_the_command_exits_by_the_verdict(recording, capsys):
    assert cli.main(["resim", str(recording), "--mode", "sensors"]) == 0
    assert "reproduced" in capsys.readouterr().out
    assert cli.main(["resim", str(recording), "--mode", "sensors", "--controller", "kp_per_s=2", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert not out["passed"] and any(s["signal"] == "PortFlowCommandExt" for s in out["signals"])
    for bad, named in ((["--tolerance", "oops"], "--tolerance"), (["--controller", "foo=1"], "foo=1"),
                       (["--mode", "plnat"], "mode must be one of plant, sensors, not 'plnat'")):
        assert cli.main(["resim", str(recording), *bad]) == 2   # bad input, not "does not reproduce"
        assert named in capsys.readouterr().err
    assert cli.main(["resim", str(recording.with_name("missing.mcap"))]) == 2
    assert "no such file" in capsys.readouterr().err


def test_the_plant_is_rebuilt_from_the_crane_file_the_recording_carries(tmp_path):
    """Recorded on a crane file with a heavier extension, which is then changed on disk: the re-simulation uses the
    attached file and reproduces (with the file on disk the sensors differ)."""
    crane = tmp_path / "mycrane.toml"
    nominal = (CRANE_DIR / "hmf680.toml").read_text()
    heavy, light = "extension_mass_kg = 650.0", "extension_mass_kg = 250.0"
    crane.write_text(nominal.replace("extension_mass_kg = 450.0", heavy))
    out = tmp_path / "line.mcap"
    run_scenario(load_scenario("line", [*SHORT, f"crane='{crane}'"]), RunOptions(out=out))
    crane.write_text(nominal.replace("extension_mass_kg = 450.0", light))
    assert resimulate(out, "plant").passed
    assert recorded_scenario(out).crane.structure.extension_mass_kg == 650.0


def test_the_valves_load_the_sets_the_recording_carries_when_the_store_is_gone(tmp_path):
    """A run whose extension valve had a committed set 20 % steeper than its data sheet; the store is then
    deleted: the re-simulation gives the valves the attached sets and reproduces."""
    store = tmp_path / "store"
    store.mkdir()
    values = factory_defaults(load_crane("hmf680").joint("extension"))
    values.update({k: 1.2 * values[k] for k in ("FlowCoefExtend1", "FlowCoefExtend2", "FlowCoefRetract1")})
    ParamStore(store / "valve-extension.json").commit(values, 1)
    out = tmp_path / "stored.mcap"
    run_scenario(load_scenario("line", [*SHORT, f"valve_store='{store}'"]), RunOptions(out=out))
    shutil.rmtree(store)
    assert resimulate(out, "plant").passed


@pytest.mark.parametrize(("options", "named"), [
    (["--tolerance", "NoSig=0.1"], "--tolerance 'NoSig=0.1': no signal 'NoSig' on the machine bus"),
    (["--tolerance", "ShoulderAngle=nan"], "--tolerance 'ShoulderAngle=nan': the tolerance must be a finite"),
    (["--tolerance", "ShoulderAngle.ShoulderAngle=-1"], "the tolerance must be a finite number, 0 or more"),
    (["--steps", "nan"], "argument --steps: must be a finite number, 0 or more, not 'nan'"),
    (["--steps", "-1"], "argument --steps: must be a finite number, 0 or more, not '-1'"),
    (["--controller", "kp_per_s=-3"], "--controller: [controller] key 'kp_per_s' = -3.0 outside"),
    (["--controller", "ki_per_s2=nan"], "--controller: [controller] key 'ki_per_s2' is NaN"),
    (["--controller", "frequency_scale=nan"], "--controller frequency_scale = nan outside"),
    (["--controller", "frequency_scale=-1"], "--controller frequency_scale = -1.0 outside"),
    (["--mode", "sensors", "--crane", "hmf999"], "--crane hmf999: no bundled crane named 'hmf999'"),
])
def test_bad_options_are_refused_before_the_re_simulation(capsys, options, named):
    assert named in refused(["resim", str(FIXTURES[0]), *options], capsys)


def test_controller_options_follow_a_scenarios_controller_table():
    assert controller_options(["kp_per_s_per_hz=inf", "flow_sharing=false", "frequency_scale=0.9"]) == {
        "kp_per_s_per_hz": float("inf"), "flow_sharing": False, "frequency_scale": 0.9}
    with pytest.raises(ResimError, match="flow_sharing is true or false"):
        controller_options(["flow_sharing=0.5"])


def test_a_changed_gain_is_judged_beside_the_recording_and_saved_as_a_run_of_its_own(recording, tmp_path, capsys):
    """The line's metrics for the recording and for kp 1.5 -> 4 side by side (both from recordings, by the same
    judge); the saved re-simulation names its source and change, and re-simulates itself exactly."""
    out = tmp_path / "kp4.mcap"
    assert cli.main(["resim", str(recording), "--controller", "kp_per_s=4", "--out", str(out), "--json"]) == 1
    result = json.loads(capsys.readouterr().out)
    assert result["changed"] == {"kp_per_s": {"recorded": 1.5, "new": 4.0}}
    before, after = result["recorded"], result["resimulated"]
    assert before["truth"] and after["truth"] and set(result["bounds"]) <= set(before["passed"])
    assert before["path_error_rms_m"] != after["path_error_rms_m"]   # the gain changed how the crane moved
    assert 0.0 < after["path_error_rms_m"] < 0.05 and after["ticks"] == before["ticks"]
    unchanged = resimulate(recording, "plant")
    assert unchanged.recorded.metrics == unchanged.resimulated.metrics   # reproduced: the same metrics
    with open(out, "rb") as f:
        run = {m.name: m.metadata for m in make_reader(f).iter_metadata()}["run"]
    assert run["resimulated_from"] == recording.name and json.loads(run["resim_controller"]) == {"kp_per_s": 4.0}
    assert resimulate(out, "plant", {"kp_per_s": 4.0}).passed   # the saved run is the re-simulated run
    assert cli.main(["resim", str(recording), "--controller", "kp_per_s=4"]) == 1
    text = capsys.readouterr().out
    assert "changed: kp_per_s 1.5 -> 4" in text and "re-simulated" in text and "path_error_rms_m" in text


def test_out_is_refused_in_the_sensors_mode_and_over_the_recording(recording, capsys):
    assert "--out: only the plant mode" in refused(["resim", str(recording), "--mode", "sensors", "--out",
                                                    str(recording.with_name("x.mcap"))], capsys)
    assert "that is the recording being re-simulated" in refused(["resim", str(recording), "--out", str(recording)],
                                                                 capsys)


def test_a_plant_from_another_crane_file_is_what_the_re_simulation_runs_on(recording, tmp_path):
    """`--plant`: the data sheet exactly (no spread) in place of the crane the run had (seed 1's spread), so the
    sensors differ (RMS above zero); without it the recording's own crane with its recorded deviations
    reproduces it (RMS 0)."""
    from cranehil.model.crane import load_crane
    result = resimulate(recording, plant=load_crane("hmf680"))
    joints = [d for d in result.signals if d.message in ("ShoulderAngle", "ElbowAngle") and d.signal == d.message]
    assert joints and all(d.rms > 0 for d in joints), joints
    assert all(d.rms == 0.0 for d in resimulate(recording).signals)


def test_plant_is_refused_outside_the_plant_mode_and_when_it_does_not_load(recording, capsys):
    assert "--plant: only the plant mode" in refused(["resim", str(recording), "--mode", "sensors", "--plant",
                                                      "hmf680"], capsys)
    assert "--plant nope" in refused(["resim", str(recording), "--plant", "nope"], capsys)
