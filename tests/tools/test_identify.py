"""Frequency identification: a known oscillation is found by the peak picker; the command's table over a small
grid stays within 10 % of the estimate, and it writes its plot; over the envelope the data sheet's estimate
fits cranes as built and the FFT the thesis's range; what it writes for the controller fits a softer crane."""

import json
import math

import numpy as np
import pytest

from cranehil.cli import main
from cranehil.model.crane import load_crane
from cranehil.rig.operator.scenario import load_scenario
from cranehil.rig.plant.as_built import as_built
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.identify import identify, lowest_peak_hz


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


SOFT = ["structure.extension_ei_scale=0.8", "structure.shoulder_stiffness_scale=0.8",
        "structure.bulk_modulus_scale=0.8"]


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
    assert 0.85 < scale < 0.95   # softer: lower, by less than √0.8 as masses and geometry stay
    assert scale == pytest.approx(float(np.exp(np.mean([math.log(r["measured_hz"] / r["estimate_hz"])
                                                          for r in rows]))), rel=1e-9)
    soft = ["plant.tolerance=0", "gain_scheduling=true", *(f"plant.{key}" for key in SOFT)]
    for joint in ("shoulder", "elbow"):
        steps = [*soft, f'steps.joint="{joint}"']
        before, after = (run_scenario(load_scenario("shoulder-steps", steps + extra),
                                      RunOptions(out=tmp_path / f"{joint}-{len(extra)}.mcap"))
                         ["residual_oscillations_m"] for extra in ([], [f"controller_model='{model}'"]))
        assert sum(after[:2]) < 0.9 * sum(before[:2]), (joint, before, after)   # retracted
        assert all(a < 1.2 * b for a, b in zip(after, before, strict=True)), (joint, before, after)
