"""Static behaviour: the beam bends like a torsion spring, K(l) = 3EI/l; the start is an equilibrium."""

import math

import numpy as np
import pytest

from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.rig.plant.crane_plant import CranePlant
from cranehil.rig.plant.dynamics import LOAD

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
POSE = {"slew": 0.0, "shoulder": 0.35, "elbow": -0.55}


def settled(plant, seconds=25.0):
    """Mean beam torque, elbow deflection and tool-centre height over the last 8 s of a blocked-valve settle."""
    samples = []
    for k in range(round(seconds / 0.01)):
        plant.advance({})
        if k * 0.01 > seconds - 8.0:
            samples.append((plant.elbow_torque(), plant.deflection(), plant.tool_centre()[1]))
    return np.mean(np.array(samples), axis=0)


def test_start_outside_the_end_stops_is_refused():
    with pytest.raises(ValueError, match=r"elbow at -0\.0500 outside its end stops"):
        CranePlant(CRANE).reset({**POSE, "elbow": -0.05, "extension": 5.0})


def test_start_is_a_static_equilibrium():
    plant = CranePlant(CRANE, load_kg=300)
    plant.reset({**POSE, "extension": 5.0})
    before = plant.tool_centre()
    for _ in range(200):
        plant.advance({})
    assert plant.tool_centre() == pytest.approx(before, abs=2e-4)
    assert plant.joint_sensors()["elbow"] == pytest.approx(POSE["elbow"], abs=1e-5)


@pytest.mark.slow
def test_deflection_is_linear_in_torque_and_stiffness_linear_in_inverse_length():
    stiffness = {}
    for l2 in (2.0, 3.5, 5.0, 7.0):
        torques, deflections = [], []
        for load in (0.0, 100.0, 200.0, 300.0, 400.0):
            plant = CranePlant(CRANE)
            plant.reset({**POSE, "extension": l2})
            plant.physics.scalars[LOAD] = load  # the load is hooked on: the crane sags and settles
            torque, deflection, _ = settled(plant)
            torques.append(torque)
            deflections.append(deflection)
        slope, intercept = np.polyfit(torques, deflections, 1)
        residual = np.array(deflections) - (slope * np.array(torques) + intercept)
        span = max(deflections) - min(deflections)
        assert np.max(np.abs(residual)) < 0.01 * span, l2  # linear in torque
        stiffness[l2] = -1.0 / slope
    inv_l = np.array([1 / length for length in stiffness])
    k = np.array(list(stiffness.values()))
    fit = np.polyfit(inv_l, k, 1)
    assert np.max(np.abs(np.polyval(fit, inv_l) - k)) < 0.01 * k.max()  # linear in 1/l
    assert fit[0] == pytest.approx(3 * CRANE.structure.extension_ei_n_m2, rel=0.02)  # the slope is 3EI


def test_tip_deflection_with_400_kg_at_full_reach_is_up_to_half_a_metre():
    """The same joint readings with and without 400 kg lifted: the beams' deflection moves the tool centre."""
    pose = {"slew": 0.0, "shoulder": 0.3, "elbow": -0.35, "extension": 7.0}  # jib level, 10 m reach
    tips = {}
    for load in (0.0, 400.0):
        plant = CranePlant(CRANE, load_kg=load)
        plant.reset(pose)
        start = plant.tool_centre()
        for _ in range(300):
            plant.advance({})
        assert plant.tool_centre() == pytest.approx(start, abs=0.01)  # a real equilibrium, not a snapshot
        tips[load] = start
    droop = tips[0.0][1] - tips[400.0][1]
    assert 0.05 < droop <= 0.5
    assert math.isfinite(droop)
