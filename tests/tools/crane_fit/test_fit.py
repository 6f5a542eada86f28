"""`cranehil fit`, graded against the truth of cranes the rig built: the plan is run on cranes as built (seed 7
at tolerance 2, seed 3 at tolerance 1), the fit reads only their machine bus, and each identified parameter
is compared with the `as_built` metadata of the recording (read here only, to grade). The tolerances each
parameter reaches are the ones asserted."""

import json
import random
from pathlib import Path

import pytest
from mcap.reader import make_reader

from cranehil.model.crane import load_crane
from cranehil.rig.plant.as_built import AsBuilt
from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.rig.scenario import load_scenario, scenario_from_text
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.crane_fit.crane_file import fitted_crane_text
from cranehil.tools.crane_fit.fit import CraneFit, fit_log
from cranehil.tools.crane_fit.plan import plan_text
from cranehil.tools.export import export
from tests.refusal import refused

HMF680 = load_crane("hmf680")
CRANES = {"seed7-tolerance2": ["seed=7", "plant.tolerance=2"], "seed3-tolerance1": ["seed=3", "plant.tolerance=1"]}
# what each estimate reaches on these cranes (flow scale: relative; dead-band: spool fraction; the rest relative)
FLOW_SCALE, DEADBAND, PUMP, MASS, STRAIN, FRICTION, PAYLOAD_KG = 0.05, 0.02, 0.02, 0.02, 0.02, 0.05, 10.0
SOFT_OIL = ["plant.structure.bulk_modulus_scale=0.8", "plant.structure.extension_ei_scale=1.1",
            "plant.structure.shoulder_stiffness_scale=1.1"]
BEAMS, OIL = 0.03, 0.03   # the beams' scale against the extension's EI as built (it carries most of the beams' share)
FREQUENCY = 0.03   # the fitted crane's ringing against the crane as built's, at the same pose
WORK_CYCLE = Path(__file__).parent / "work-cycle.toml"


def plan_recording(folder: Path, sets: list[str]) -> Path:
    out = folder / "plan.mcap"
    scenario = scenario_from_text(plan_text(HMF680, "hmf680"), "plan.toml", sets)
    run_scenario(scenario, RunOptions(out=out, writer_process=False))
    return out


def as_built(path: Path) -> tuple[AsBuilt, dict]:
    with path.open("rb") as f:
        run = next(r.metadata for r in make_reader(f).iter_metadata() if r.name == "run")
    return AsBuilt.from_dict(json.loads(run["as_built"])), run


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """The plan's recording on a crane of CRANES, run once per module."""
    made: dict[str, Path] = {}

    def plan_on(name: str) -> Path:
        if name not in made:
            made[name] = plan_recording(tmp_path_factory.mktemp(name), CRANES[name])
        return made[name]
    return plan_on


@pytest.fixture(scope="module")
def fits(dask_cluster):
    """Each log's fit, made once per module."""
    made: dict[Path, CraneFit] = {}

    def fit_of(path: Path) -> CraneFit:
        if path not in made:
            made[path] = fit_log(path, HMF680, dask_cluster)
        return made[path]
    return fit_of


@pytest.fixture(params=sorted(CRANES))
def planned(request, plans) -> Path:
    return plans(request.param)


@pytest.mark.slow
def test_every_identified_parameter_is_within_its_tolerance_of_the_crane_as_built(planned, fits):
    built, _ = as_built(planned)
    true = built.crane(HMF680)
    fit = fits(planned)
    for joint, dirs in fit.valves.items():
        for direction, d in dirs.items():
            curve = getattr(true.joint(joint).flow, direction)
            assert (d.flow_scale.identified and d.deadband.identified) or joint == "shoulder", (joint, direction)
            expected = built.valves[joint].flow_scale
            if d.flow_scale.identified:
                assert d.flow_scale.value == pytest.approx(expected, rel=FLOW_SCALE), (joint, direction)
            if d.deadband.identified:
                assert d.deadband.value == pytest.approx(curve.deadband, abs=DEADBAND), (joint, direction)
    s = fit.statics
    assert s.payload_kg.value == pytest.approx(0.0, abs=PAYLOAD_KG)
    assert s.mass_scale.value == pytest.approx(built.structure["mass_scale"], rel=MASS)
    assert s.strain_factor.value == pytest.approx(built.structure["strain_gauge_scale"], rel=STRAIN)
    assert fit.friction.value == pytest.approx(built.structure["friction_scale"], rel=FRICTION)
    assert fit.pump_flow_m3s.value == pytest.approx(true.pump_flow_m3s, rel=PUMP)
    assert fit.springs.beams.value == pytest.approx(built.structure["extension_ei_scale"], rel=BEAMS)
    assert fit.springs.oil.value == pytest.approx(built.structure["bulk_modulus_scale"], rel=OIL)
    assert all(e.identified for name, e in fit.estimates().items() if not name.startswith("valves.shoulder"))


@pytest.mark.slow
def test_the_fit_moves_off_the_data_sheet_towards_the_truth(planned, fits):
    """Each estimate is nearer the crane as built than the data sheet is, where the crane is off its sheet by
    more than the estimate's tolerance (a fit that returned the sheet would fail here)."""
    built, _ = as_built(planned)
    fit = fits(planned)
    pairs = [(fit.statics.mass_scale.value, built.structure["mass_scale"], MASS),
             (fit.friction.value, built.structure["friction_scale"], FRICTION),
             (fit.pump_flow_m3s.value / HMF680.pump_flow_m3s, built.pump_flow_scale, PUMP),
             (fit.springs.beams.value, built.structure["extension_ei_scale"], BEAMS),
             (fit.springs.oil.value, built.structure["bulk_modulus_scale"], OIL),
             *((d.flow_scale.value, built.valves[j].flow_scale, FLOW_SCALE) for j, dirs in fit.valves.items()
               for d in dirs.values())]
    off = [(value, truth) for value, truth, tol in pairs if abs(truth - 1.0) > tol]
    assert off, "this crane is its data sheet within every tolerance: nothing to move towards"
    assert all(abs(value - truth) < abs(1.0 - truth) for value, truth in off), off


@pytest.mark.slow
@pytest.mark.parametrize("pose", [(20.0, -70.0, 3.5), (20.0, -70.0, 5.4), (45.0, -100.0, 6.5)])
def test_the_fitted_crane_rings_like_the_crane_as_built(planned, tmp_path, pose, fits):
    """Both plants kicked at rest (tools/identify's impulse test, the strain's FFT): the fitted crane's lowest
    frequency within 3 % of the crane as built's, at the plan's two configurations and at one it never saw
    (steeper, further out), and nearer to it than the data sheet's own, or within 1 % where the sheet is nearer
    still (the crane as built has its mass and stiffness off the sheet in ways whose frequencies cancel)."""
    from cranehil.tools.identify import ImpulseTest, impulse_test
    built, _ = as_built(planned)
    fitted = load_crane_text(fitted_crane_text(fits(planned)), tmp_path)
    plants = ((HMF680, built), (fitted, AsBuilt()), (HMF680, AsBuilt()))
    true_hz, fitted_hz, sheet_hz = (impulse_test(ImpulseTest(crane, deviations, *pose, 0.0, 10.0)).measured_hz
                                    for crane, deviations in plants)
    assert fitted_hz == pytest.approx(true_hz, rel=FREQUENCY)
    assert abs(fitted_hz - true_hz) < max(abs(sheet_hz - true_hz), 0.01 * true_hz), (fitted_hz, true_hz, sheet_hz)


@pytest.mark.slow
def test_soft_oil_and_stiff_beams_are_told_apart(tmp_path, fits):
    """A crane whose oil is a fifth softer than its sheet (air in it) and whose beams are a tenth stiffer: one
    scale for every spring could not come within 3 % of both; the beams' and the oil's each do."""
    planned = plan_recording(tmp_path, ["seed=5", "plant.tolerance=1", *SOFT_OIL])
    built, _ = as_built(planned)
    springs = fits(planned).springs
    assert springs.beams.value == pytest.approx(built.structure["extension_ei_scale"], rel=BEAMS), springs
    assert springs.oil.value == pytest.approx(built.structure["bulk_modulus_scale"], rel=OIL), springs


def machine_log(recording: Path, out: Path, drop: float = 0.0) -> Path:
    """The recording's machine bus as a candump log, `drop` of its frames lost at random (seeded)."""
    export(LogFrames(recording, FrameFilter(buses={"machine"})), out)
    if drop:
        rng = random.Random(11)
        lines = out.read_text().splitlines(keepends=True)
        out.write_text("".join(line for line in lines if rng.random() >= drop))
    return out


@pytest.mark.slow
def test_a_candump_log_of_the_machine_bus_alone_gives_the_same_fit(planned, tmp_path, dask_cluster, fits):
    """No rig bus (the plant's truth) and no cranehil metadata: the fit is the same."""
    full = fits(planned).estimates()
    bare = fit_log(machine_log(planned, tmp_path / "machine.log"), HMF680, dask_cluster).estimates()
    for name, e in full.items():
        assert bare[name].identified == e.identified, name
        assert bare[name].value == pytest.approx(e.value, rel=0.01, abs=0.5 if name == "payload_kg" else 1e-6), name


@pytest.mark.slow
def test_a_log_with_dropped_frames_still_fits_within_the_tolerances(planned, tmp_path, dask_cluster):
    built, _ = as_built(planned)
    log = machine_log(planned, tmp_path / "lossy.log", drop=0.03)
    fit = fit_log(log, HMF680, dask_cluster)
    assert fit.statics.mass_scale.value == pytest.approx(built.structure["mass_scale"], rel=MASS)
    assert fit.friction.value == pytest.approx(built.structure["friction_scale"], rel=FRICTION)
    assert fit.valves["elbow"]["extend"].flow_scale.value == pytest.approx(built.valves["elbow"].flow_scale,
                                                                           rel=FLOW_SCALE)


@pytest.fixture(scope="module")
def work_cycle(tmp_path_factory) -> Path:
    """The work cycle on the seed-7 crane as built, its joint sensors calibrated exactly (gain 1, no offset): a
    sensor's gain and zero are set against a reference the bus does not carry and no crane file holds (the wire
    sensor's 0.4 % of 3.5 m is 15 mm), so with them as built the re-simulation of any crane file, even the
    crane as built's own, differs from the recording by them (there, the fitted crane comes 1.0 to 3.6 times
    as close to the angles and the extension's length as the data sheet)."""
    out = tmp_path_factory.mktemp("cycle") / "cycle.mcap"
    calibrated = [f"plant.sensors.{joint}.{key}={value}" for joint in ("slew", "shoulder", "elbow", "extension")
                  for key, value in (("gain", 1.0), ("offset", 0.0))]
    run_scenario(load_scenario(str(WORK_CYCLE), CRANES["seed7-tolerance2"] + calibrated),
                 RunOptions(out=out, writer_process=False))
    return out


@pytest.mark.slow
def test_what_a_log_never_excited_keeps_the_data_sheet_and_says_so(work_cycle, tmp_path, fits):
    """The work cycle never opens the valves past the pump, never holds the extension's lever alone and holds
    the slew's only twice, and rests twice: pump, friction, the slew's flow, the statics and the springs (two
    releases) are not identified, and the crane file says so beside the data sheet's values it keeps."""
    fit = fits(work_cycle)
    assert not fit.pump_flow_m3s.identified and not fit.friction.identified
    assert not fit.springs.beams.identified and not fit.springs.oil.identified
    assert len(fit.releases) == 2 and "2 release(s) that rang" in fit.springs.oil.note, fit.springs
    assert not fit.valves["slew"]["extend"].flow_scale.identified
    assert not fit.statics.mass_scale.identified and not fit.statics.payload_kg.identified
    text = fitted_crane_text(fit)
    assert "flow_lpm = 30.0 # not identified" in text and "viscous_n_per_m_s = 50000.0 # not identified" in text
    assert load_crane_text(text, tmp_path).pump_flow_m3s == HMF680.pump_flow_m3s


def load_crane_text(text: str, folder: Path):
    path = folder / "fitted.toml"
    path.write_text(text)
    return load_crane(path)


@pytest.mark.slow
def test_the_fitted_crane_file_loads_and_a_scenario_runs_on_it(plans, tmp_path, capsys, dask_cluster):
    """`cranehil fit` on the tests' running cluster (--scheduler), its crane file loaded and driven."""
    recording = plans("seed7-tolerance2")
    from cranehil.cli import main
    out = tmp_path / "my-crane.toml"
    scheduler = dask_cluster.scheduler_info()["address"]
    assert main(["fit", str(recording), "--out", str(out), "--json", "--scheduler", scheduler]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["estimates"]["pump_flow_m3s"]["identified"]
    crane = load_crane(out)
    assert crane.name == "hmf680-fitted" and crane.pump_flow_m3s == pytest.approx(
        printed["estimates"]["pump_flow_m3s"]["value"], rel=1e-3)
    assert out.read_text().startswith(f"# Fitted by `cranehil fit` to {recording.name}")
    run = run_scenario(load_scenario("line", ["path.legs_m=[[0.3, 0.0]]", f"crane='{out}'"]),
                       RunOptions(out=tmp_path / "line.mcap"))
    assert all(run["passed"].values()), run


def test_bad_input_is_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "x.toml"
    assert "give a LOG" in refused(["fit", "--out", str(out)], capsys)
    assert "no such file" in refused(["fit", str(tmp_path / "none.mcap"), "--out", str(out)], capsys)
    assert "a .toml file" in refused(["fit", "--plan", "--out", str(tmp_path / "plan.txt")], capsys)
    bad = tmp_path / "bad.log"
    bad.write_text("not a candump line\n")
    assert "bad.log" in refused(["fit", str(bad), "--out", str(out)], capsys)
    other = tmp_path / "other.log"
    other.write_text("(1.000000) can0 123#1122\n(1.010000) can0 124#33\n")   # frames, but not this crane's
    assert "other.log: no valve commands" in refused(["fit", str(other), "--out", str(out)], capsys)
    assert "--crane usewood: the fit models PVG sections" in refused(["fit", str(other), "--out", str(out),
                                                                      "--crane", "usewood"], capsys)
    assert "--crane nope" in refused(["fit", "--plan", "--out", str(out), "--crane", "nope"], capsys)
    assert "--load-kg: only with --plan" in refused(["fit", str(other), "--out", str(out), "--load-kg", "5"], capsys)
    assert "--workers: only when fitting a LOG" in refused(["fit", "--plan", "--out", str(out), "--workers", "2"],
                                                           capsys)
    assert "--scheduler: only when fitting a LOG" in refused(["fit", "--plan", "--out", str(out), "--scheduler",
                                                             "tcp://127.0.0.1:1"], capsys)
    assert "--workers 0: must be at least 1" in refused(["fit", str(other), "--out", str(out), "--workers", "0"],
                                                        capsys)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(bytes(range(100)))
    assert "junk.mcap: not a readable MCAP" in refused(["fit", str(junk), "--out", str(out)], capsys)
    assert not out.exists()


def test_the_plan_is_a_scenario_inside_the_envelope_with_every_test_the_fit_needs(tmp_path, capsys):
    from cranehil.cli import main
    out = tmp_path / "plan.toml"
    assert main(["fit", "--plan", "--out", str(out), "--load-kg", "100"]) == 0
    scenario = load_scenario(str(out))
    levers = [dict(seg.lever) for seg in scenario.segments if seg.lever]
    assert scenario.load_kg == 100 and not scenario.gain_scheduling
    assert {j for lv in levers for j, pct in lv.items() if pct} == {"slew", "shoulder", "elbow", "extension"}
    assert any(sum(1 for pct in lv.values() if abs(pct) == 100) >= 3 for lv in levers)   # the pump's limit
    assert min(abs(pct) for lv in levers for pct in lv.values() if pct) <= 2          # near the dead-band
    assert sum(seg.settling for seg in scenario.segments) >= 8                         # releases that ring


@pytest.mark.slow
def test_a_work_cycle_on_the_fitted_crane_comes_closer_to_its_recording_than_on_the_data_sheet(
        plans, tmp_path, work_cycle, fits):
    """A scenario the fit did not see (the lever work cycle), re-simulated with its plant built from the fitted
    crane file and from the data sheet. Against the recording, on the fitted crane: each joint's position and
    each boom cylinder's pressures at least twice as close as on the data sheet (measured 5.4 to 10.7 times
    for the positions, 4.5 to 5.0 for the pressures), the extension cylinder's rod pressure too (3.7); its
    piston pressure 1.3 times (1.6: on either crane it stays within 0.3 bar RMS of the recording, under the
    pressure sensor's own noise of 0.5 bar, which the re-simulation's seeded noise cancels and a real crane's
    would not; the crane as built's own file, without its friction's Coulomb part, reaches only 1.2)."""
    from cranehil.tools.resim import resimulate
    fit = fits(plans("seed7-tolerance2"))
    fitted = load_crane_text(fitted_crane_text(fit), tmp_path)
    rms = {name: {f"{d.message}.{d.signal}": d.rms for d in resimulate(work_cycle, plant=crane).signals}
           for name, crane in (("fitted", fitted), ("sheet", HMF680))}
    closer = {signal: rms["sheet"][signal] / rms["fitted"][signal] for signal in (
        "SlewAngle.SlewAngle", "ShoulderAngle.ShoulderAngle", "ElbowAngle.ElbowAngle",
        "ExtensionLength.ExtensionLength", "CylinderPressures_Extension.RodPressure",
        *(f"CylinderPressures_{j}.{side}Pressure" for j in ("Shoulder", "Elbow") for side in ("Piston", "Rod")))}
    assert all(ratio > 2.0 for ratio in closer.values()), closer
    piston = "CylinderPressures_Extension.PistonPressure"
    assert rms["sheet"][piston] > 1.3 * rms["fitted"][piston], rms
