"""The crane as built: tolerance 0 is the data sheet, the draw is seeded and as wide as documented, explicit
deviations win, the plant gets the deviated crane while the valves and the controller keep the nominal one,
and a steeper spool really moves its cylinder faster."""

import math

import numpy as np
import pytest

from cranehil.config import Config, ConfigError
from cranehil.dbc.codec import bus_codecs
from cranehil.model.crane import load_crane
from cranehil.rig.plant.as_built import CUT_SIGMA, SPREAD, AsBuilt, as_built
from cranehil.rig.plant.crane_plant import CranePlant
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import build_nodes

NOMINAL = load_crane("hmf680")


def _plant_table(**keys) -> Config:
    return Config(keys, "test", "plant")


def test_tolerance_zero_is_the_data_sheet():
    built = as_built(_plant_table(tolerance=0.0), seed=7)
    crane = built.crane(NOMINAL)
    assert crane.structure == NOMINAL.structure and crane.pump_flow_m3s == NOMINAL.pump_flow_m3s
    for j, spec in NOMINAL.joints.items():
        assert crane.joint(j).flow.constants() == spec.flow.constants()
        assert (built.sensors[j].offset, built.sensors[j].gain) == (0.0, 1.0)


def test_the_draw_is_seeded_and_as_wide_as_documented():
    assert as_built(None, 3) == as_built(None, 3)
    assert as_built(None, 3) != as_built(None, 4)
    flows = np.array([as_built(None, seed).valves["elbow"].flow_scale for seed in range(600)])
    assert flows.mean() == pytest.approx(1.0, abs=0.006)
    assert flows.std() == pytest.approx(0.95 * SPREAD["flow_scale"], rel=0.08)   # truncated at 2.5 sigma: -5 %
    assert np.abs(flows - 1.0).max() <= CUT_SIGMA * SPREAD["flow_scale"] + 1e-12
    assert min(as_built(_plant_table(tolerance=3.0), seed).structure["friction_scale"] for seed in range(300)) > 0
    doubled = np.array([as_built(_plant_table(tolerance=2.0), seed).valves["elbow"].flow_scale
                        for seed in range(600)])
    assert doubled.std() == pytest.approx(2 * flows.std(), rel=1e-9)


def test_explicit_deviations_override_the_draw_and_reach_the_crane():
    table = _plant_table(pump_flow_scale=0.8, valves={"extension": {"flow_scale": 1.25, "deadband_scale": 1.25}},
                         structure={"extension_ei_scale": 0.8}, sensors={"shoulder": {"offset": 0.01}})
    built = as_built(table, seed=1)
    crane = built.crane(NOMINAL)
    nominal, steep = NOMINAL.joint("extension").flow.extend, crane.joint("extension").flow.extend
    assert steep.deadband == pytest.approx(1.25 * nominal.deadband)
    assert steep.coefficients == pytest.approx(tuple(1.25 * c for c in nominal.coefficients))
    assert crane.pump_flow_m3s == pytest.approx(0.8 * NOMINAL.pump_flow_m3s)
    assert crane.structure.extension_ei_n_m2 == pytest.approx(0.8 * NOMINAL.structure.extension_ei_n_m2)
    assert built.sensors["shoulder"].offset == 0.01
    assert built.valves["elbow"] == as_built(None, 1).valves["elbow"]   # the rest stays as drawn
    assert AsBuilt.from_dict(built.as_dict()) == built


@pytest.mark.parametrize(("key", "message"), [
    ("plant.valves.extension.flow_scal=1.2", r"\[plant.valves.extension\] unknown key\(s\): flow_scal"),
    ("plant.valves.telescope.flow_scale=1.2", r"\[plant.valves\] unknown key\(s\): telescope"),
    ("plant.structure.ei=0.9", r"\[plant.structure\] unknown key\(s\): ei"),
    ("plant.tolerence=1", r"\[plant\] unknown key\(s\): tolerence"),
    ("plant.tolerance=-1", r"\[plant\] key 'tolerance' = -1.0 outside")])
def test_bad_deviations_are_refused_naming_the_key(key, message):
    with pytest.raises(ConfigError, match=message):
        load_scenario("line", [key])


def test_the_plant_is_built_as_built_while_valves_and_controller_keep_the_data_sheet(tmp_path):
    scenario = load_scenario("line", ["plant.tolerance=0", "plant.valves.extension.flow_scale=1.25",
                                      "plant.structure.mass_scale=1.1"])
    nodes, _, _ = build_nodes(scenario, bus_codecs(), tmp_path / "x.mcap", record=False)
    plant = next(n for n in nodes if n.name == "Plant")
    valve = next(n for n in nodes if n.name == "Valve3")
    controller = next(n for n in nodes if n.name == "Controller")
    assert plant.crane.joint("extension").flow.retract.coefficients == pytest.approx(
        tuple(1.25 * c for c in NOMINAL.joint("extension").flow.retract.coefficients))
    assert plant.crane.structure.shoulder_mass_kg == pytest.approx(1.1 * NOMINAL.structure.shoulder_mass_kg)
    assert valve.params.flow_characteristic().constants() == pytest.approx(NOMINAL.joint("extension").flow.constants())
    assert controller.crane.structure == NOMINAL.structure
    assert controller.crane.joint("extension").flow == NOMINAL.joint("extension").flow


def _extension_travel_m(flow_scale: float) -> float:
    """How far the extension runs in 1 s with its spool held at 60 %, once steady (the physics alone)."""
    built = as_built(_plant_table(tolerance=0.0, valves={"extension": {"flow_scale": flow_scale}}), 1)
    crane = built.crane(NOMINAL)
    plant = CranePlant(crane, physics=built.physics(crane))
    plant.reset({"slew": 0.0, "shoulder": math.radians(20), "elbow": math.radians(-20), "extension": 3.0})
    for _ in range(150):   # the start: pressure builds until the holding valve opens (about 1.2 s)
        plant.advance({"extension": 0.6})
    start = plant.joint_sensors()["extension"]
    for _ in range(100):
        plant.advance({"extension": 0.6})
    return plant.joint_sensors()["extension"] - start


def test_a_steeper_spool_moves_its_cylinder_faster_by_its_flow_gain():
    nominal, steep = _extension_travel_m(1.0), _extension_travel_m(1.25)
    assert nominal > 0.02
    assert steep / nominal == pytest.approx(1.25, rel=0.01)   # pressure-compensated: flow follows the spool
