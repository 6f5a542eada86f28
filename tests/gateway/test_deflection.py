"""Deflection compensation: the strain-gauge estimate against the plant's bend, and the 400 kg line."""

import pytest

from cranehil.gateway.deflection import DeflectionEstimator
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.rig.plant.as_built import as_built
from cranehil.rig.plant.crane_plant import CranePlant
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
STRUCTURE = CRANE.structure


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("load_kg", [100.0, 400.0])
@pytest.mark.parametrize("extension_m", [3.0, 7.0])
def test_the_data_sheets_estimate_from_strain_is_within_a_fifth_of_the_true_bend_of_cranes_as_built(
        seed, load_kg, extension_m):
    """The estimator knows the nominal EI and gauge factor; the crane's own differ by their spread (tolerance 1)."""
    built = as_built(None, seed)
    crane = built.crane(CRANE)
    plant = CranePlant(crane, load_kg=load_kg, physics=built.physics(crane))
    plant.reset({"slew": 0.0, "shoulder": 0.3, "elbow": -0.5, "extension": extension_m})
    estimator = DeflectionEstimator(STRUCTURE.strain_per_torque_um_m_per_n_m, STRUCTURE.extension_ei_n_m2)
    estimate, true = estimator.raw(plant.strain(), extension_m), plant.deflection()
    assert true < -0.002   # the beam sags, by more than 1.4 cm at the tip
    assert abs(estimate - true) < 0.2 * abs(true)
    assert abs(estimate - true) * extension_m < 0.02   # at the tip
    assert estimate != pytest.approx(true, rel=1e-6)   # the crane is not its data sheet


def test_the_filter_is_slow_against_the_structure():
    estimator = DeflectionEstimator(STRUCTURE.strain_per_torque_um_m_per_n_m, STRUCTURE.extension_ei_n_m2, 1.0)
    estimator.update(0.0, 5.0, 0.02)
    after_half_a_period = [estimator.update(500.0, 5.0, 0.02) for _ in range(10)][-1]  # 0.2 s at ~2.5 Hz
    assert abs(after_half_a_period) < 0.2 * abs(estimator.raw(500.0, 5.0))


@pytest.mark.slow
def test_400_kg_line_stays_on_the_line_only_with_compensation(tmp_path):
    on = run_scenario(load_scenario("deflection-line"), RunOptions(out=tmp_path / "on.mcap"))
    off = run_scenario(load_scenario("deflection-line", ["deflection_compensation=false"]),
                       RunOptions(out=tmp_path / "off.mcap"))
    assert all(on["passed"].values())
    # uncompensated, the tool sinks as the beam bends more with the extension: the line turns down by ~1.3°
    assert off["heading_error_max_deg"] > 1.0 and on["heading_error_max_deg"] < 0.2 * off["heading_error_max_deg"]
    assert on["path_error_rms_m"] < 0.35 * off["path_error_rms_m"]
