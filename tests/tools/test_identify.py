"""Frequency identification: a known oscillation is found by the peak picker; the command's table over a small
grid stays within 10 % of the estimate, and it writes its plot; over the envelope the data sheet's estimate
fits cranes as built and the FFT the thesis's range; what it writes for the controller fits a softer crane."""

import json
import math

import numpy as np
import pytest

from cranehil.cli import main
from cranehil.model.crane import load_crane
from cranehil.rig.plant.as_built import as_built
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.identify import identify, lowest_peak_hz
from tests.refusal import refused


def test_the_lowest_clear_peak_is_found_between_bins():
    t = np.arange(1000) * 0.01
    signal = np.exp(-0.05 * t) * np.sin(2 * math.pi * 1.37 * t) + 0.3 * np.sin(2 * math.pi * 4.1 * t)
    assert lowest_peak_hz(signal, 0.01) == pytest.approx(1.37, abs=0.01)
    assert lowest_peak_hz(signal + 5.0, 0.01) == pytest.approx(1.37, abs=0.01)   # a DC offset is removed


def test_the_command_over_a_small_grid(tmp_path, capsys):
    plot = tmp_path / "f.png"
    assert main(["identify", "--shoulder-deg", "20", "--elbow-deg", "-65", "--extension-m", "2.0,7.0",
                 "--load-kg", "0,400", "--json", "--plot", str(plot)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 4 and all(abs(r["error"]) < 0.10 for r in rows)
    by = {(r["extension_m"], r["load_kg"]): r["measured_hz"] for r in rows}
    assert by[(7.0, 400)] < by[(2.0, 400)] and by[(2.0, 400)] < by[(2.0, 0)]   # longer, heavier: lower
    assert plot.stat().st_size > 5000 and plot.read_bytes()[:4] == b"\x89PNG"


@pytest.fixture(scope="module")
def envelope(dask_cluster) -> dict[int, list]:
    """The impulse tests over the whole grid on three cranes as built (tolerance 1)."""
    crane = load_crane("hmf680")
    return {seed: identify(crane, built=as_built(None, seed), client=dask_cluster) for seed in (1, 2, 3)}


@pytest.mark.slow
def test_the_data_sheets_estimate_is_within_10_percent_of_every_crane_as_built(envelope):
    """What the controller schedules its gains on (Münzer §2.5, from the nominal crane) against the FFT of the
    crane as built, over the envelope: stiffnesses, masses and oil spread by their tolerances."""
    for seed, rows in envelope.items():
        worst = max(rows, key=lambda r: abs(r.error))
        assert abs(worst.error) < 0.10, (seed, worst)
    one, two = ([r.measured_hz for r in envelope[seed]] for seed in (1, 2))
    assert max(abs(a / b - 1.0) for a, b in zip(one, two, strict=True)) > 0.02   # the cranes do differ


@pytest.mark.slow
def test_the_envelopes_frequencies_are_the_thesiss_where_the_thesis_measured(envelope):
    """The thesis measured 0.95-3.8 Hz. The grid reaches beyond its tests: below 0.95 Hz only long and loaded
    (the extension out at 4.5 m or more with 200 kg or more: short cylinder lever arms, a heavy tip), above
    3.8 Hz only fully retracted (2 m): everywhere else within the thesis's range."""
    for rows in envelope.values():
        freqs = [r.measured_hz for r in rows]
        assert min(freqs) > 0.5 and max(freqs) < 6.5
        for r in rows:
            if r.measured_hz < 0.95:
                assert r.extension_m >= 4.5 and r.load_kg >= 200, r
            elif r.measured_hz > 3.8:
                assert r.extension_m == 2.0, r
        inside = [r for r in rows if r.extension_m == 4.5 and r.load_kg < 400]
        assert all(0.95 <= r.measured_hz <= 3.8 for r in inside)


SOFTER = 0.8   # every stiffness of the crane: the beams' (extension EI, shoulder) and the oil's (bulk modulus)
SOFT = [f"structure.{key}={SOFTER}" for key in ("extension_ei_scale", "shoulder_stiffness_scale", "bulk_modulus_scale")]


@pytest.mark.slow
def test_what_identification_writes_makes_the_scheduled_gains_fit_a_crane_20_percent_softer(tmp_path, capsys):
    """Beams and oil 20 % softer than the data sheet: the crane rings lower than the controller estimates.
    Identified and written, the frequency factor moves the schedule (position gains, damping) to the crane, and
    shoulder and elbow steps ring less retracted, where the crane is stiff and the damping tables are steep in
    frequency. Fully extended the estimate lies below the tables' lowest frequency either way (they hold their
    end values there), so the factor cannot move the damping: no step may ring much more (at most 1.2x)."""
    model = tmp_path / "model.json"
    plant = [arg for key in SOFT for arg in ("--plant", key)]
    assert main(["identify", "--tolerance", "0", *plant, "--write-model", str(model), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    scale = json.loads(model.read_text())["frequency_scale"]
    nominal_model = tmp_path / "nominal.json"   # the data sheet's crane, identified the same way
    assert main(["identify", "--tolerance", "0", "--write-model", str(nominal_model), "--json"]) == 0
    nominal_rows = json.loads(capsys.readouterr().out)
    nominal = json.loads(nominal_model.read_text())["frequency_scale"]
    # the beams' springs and each cylinder's hydraulic spring (A²β/V) SOFTER times as stiff, the masses as they
    # were (domain §4-5): every mode of the crane rings √SOFTER times as fast, at every pose and load, so the factor
    # the controller needs is √SOFTER times what the data sheet's crane needs
    pose = ("shoulder_deg", "elbow_deg", "extension_m", "load_kg")
    assert [[r[k] for k in pose] for r in rows] == [[r[k] for k in pose] for r in nominal_rows]
    assert [r["measured_hz"] / n["measured_hz"] for r, n in zip(rows, nominal_rows, strict=True)] == \
        pytest.approx([math.sqrt(SOFTER)] * len(rows), rel=0.015)
    assert scale / nominal == pytest.approx(math.sqrt(SOFTER), rel=0.005)
    soft = ["plant.tolerance=0", "gain_scheduling=true", *(f"plant.{key}" for key in SOFT)]
    for joint in ("shoulder", "elbow"):
        steps = [*soft, f'steps.joint="{joint}"']
        before, after = (run_scenario(load_scenario("shoulder-steps", steps + extra),
                                      RunOptions(out=tmp_path / f"{joint}-{len(extra)}.mcap"))
                         ["residual_oscillations_m"] for extra in ([], [f"controller_model='{model}'"]))
        assert sum(after[:2]) < 0.9 * sum(before[:2]), (joint, before, after)   # retracted
        assert all(a < 1.2 * b for a, b in zip(after, before, strict=True)), (joint, before, after)


@pytest.fixture
def no_tests(monkeypatch):
    """Bad input is refused before any impulse test: a Dask cluster started for them fails the test at once."""
    def started(*args, **kwargs):
        raise AssertionError("the impulse tests started")
    monkeypatch.setattr("cranehil.tools.batch.dask_client", started)


ONE = ["--shoulder-deg", "20", "--elbow-deg", "-65", "--extension-m", "2", "--load-kg", "0"]


@pytest.mark.parametrize(("options", "named"), [
    (["--load-kg", "9000"], "--load-kg = 9000 kg is above what hmf680 may lift: rated 400 kg, 500 kg"),
    (["--load-kg", "-5"], "--load-kg = -5 kg"),
    (["--shoulder-deg", "200"], "--shoulder-deg = 200° is outside the shoulder's range on hmf680"),
    (["--extension-m", "9"], "--extension-m = 9 m is outside the extension's range"),
    (["--seconds", "-1"], "--seconds -1: "),
    (["--seconds", "nan"], "--seconds nan: "),
    (["--seconds", "0"], "--seconds 0: "),
])
def test_bad_input_is_refused_before_any_test(capsys, no_tests, options, named):
    assert named in refused(["identify", *ONE, *options], capsys)


@pytest.mark.parametrize("flag", ["--plot", "--write-model"])
@pytest.mark.parametrize("where", ["folder", "under a file"])
def test_an_output_that_cannot_be_written_is_refused_before_any_test(tmp_path, capsys, no_tests, flag, where):
    (tmp_path / "folder").mkdir()
    (tmp_path / "file").write_text("")
    out = tmp_path / ("folder" if where == "folder" else "file/x")
    err = refused(["identify", *ONE, flag, str(out)], capsys)
    assert f"{flag} {out}: " in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "folder"] and not any((tmp_path / "folder").iterdir())


def test_the_default_grid_keeps_what_another_crane_reaches_and_its_locked_joint_where_it_is_locked():
    """The default grid is the HMF 680's envelope: on usewood (no telescope, a narrower elbow) identification keeps
    only the poses it reaches and its extension where it is locked; a value the user gives outside is refused."""
    from cranehil.commands.identify import _checked_grid
    from cranehil.config import ConfigError
    from cranehil.model.crane import CRANE_DIR, load_crane
    from cranehil.tools.envelope import ENVELOPE
    usewood = load_crane(CRANE_DIR / "usewood.toml")
    grid, total = _checked_grid(dict(ENVELOPE), usewood)
    elbow = usewood.joint("elbow")
    assert grid["extension_m"] == (usewood.joint("extension").minimum,)
    assert grid["elbow_deg"] and all(math.radians(v) >= elbow.minimum for v in grid["elbow_deg"])
    assert set(grid["elbow_deg"]) < set(ENVELOPE["elbow_deg"]) and total == math.prod(map(len, grid.values()))
    with pytest.raises(ConfigError, match="--elbow-deg = -20"):
        _checked_grid({**ENVELOPE, "elbow_deg": (-20.0, -65.0)}, usewood)
