"""Faults in the crane itself, on the plant: a burst hose behind an over-centre valve holds the load and one
without vents its chamber; pump loss, a dropped load, a stuck and a slow spool."""

import math

import pytest

from cranehil.model.crane import load_crane
from cranehil.rig.faults.plant_faults import PlantFaults, hose_orifice_gain
from cranehil.rig.faults.spec import Fault
from cranehil.rig.plant import dynamics
from cranehil.rig.plant.crane_plant import CranePlant

CRANE = load_crane("hmf680")
POSE = {"slew": 0.0, "shoulder": math.radians(30), "elbow": math.radians(-40), "extension": 3.0}
BAR = 1e5


def plant(load_kg: float = 400.0) -> CranePlant:
    p = CranePlant(CRANE, load_kg)
    p.reset(POSE)
    return p


def run(p: CranePlant, faults: PlantFaults, seconds: float, refs: dict[str, float], t0: float = 0.0) -> float:
    t = t0
    for _ in range(round(seconds / 0.01)):
        faults.update(p, t)
        p.advance(faults.spool_references(refs, t, 0.01))
        t += 0.01
    return t


def burst(joint: str, chamber: str, at_s: float = 0.0) -> PlantFaults:
    return PlantFaults([Fault(0, "hose_burst", joint, at_s, None, {"chamber": chamber, "bore_mm": 6.0})])


def test_the_orifice_of_a_burst_hose():
    # Cd·A·√(2/ρ) for 6 mm: 0.7 · 2.827e-5 m² · 0.04795 = 9.49e-7 m³/s/√Pa, 180 L/min at 100 bar
    assert hose_orifice_gain(6.0) == pytest.approx(9.49e-7, rel=0.01)
    assert hose_orifice_gain(6.0) * math.sqrt(100 * BAR) * 6e4 == pytest.approx(180, rel=0.01)


def test_a_burst_hose_behind_the_holding_valve_keeps_the_load():
    p = plant()
    elbow = p.joint_sensors()["elbow"]
    run(p, burst("elbow", "A"), 2.0, {})
    assert p.burst_ports("elbow") == (True, False)
    assert abs(p.joint_sensors()["elbow"] - elbow) < 5e-4            # rad: held
    assert p.pressures("elbow")[0] > 50 * BAR                         # the piston side still carries the load


def test_lowering_with_the_burst_hose_the_holding_valve_still_meters_the_load():
    """The burst line is a second way to tank after the piloted holding valve, which keeps metering the load: the
    elbow lowers a little faster, not in free fall."""
    whole, broken = plant(), plant()
    run(whole, PlantFaults([]), 1.5, {"elbow": -0.5})
    run(broken, burst("elbow", "A"), 1.5, {"elbow": -0.5})
    drop_whole = POSE["elbow"] - whole.joint_sensors()["elbow"]
    drop_broken = POSE["elbow"] - broken.joint_sensors()["elbow"]
    assert 0 < drop_whole < drop_broken < 1.5 * drop_whole


def test_a_burst_hose_without_a_holding_valve_vents_its_chamber():
    p = plant()
    run(p, burst("elbow", "B"), 1.0, {})
    assert p.pressures("elbow")[1] < p.physics.scalars[dynamics.P_TANK] + 2 * BAR


def test_pump_loss_stops_the_pump_for_its_time_and_a_dropped_load_is_gone():
    p = plant()
    q = float(p.physics.scalars[dynamics.Q_PUMP])
    loss = PlantFaults([Fault(0, "pump_loss", "", 0.0, 1.0, {"flow_scale": 0.0})])
    shoulder = p.joint_sensors()["shoulder"]
    t = run(p, loss, 0.8, {"shoulder": 0.6})
    assert p.physics.scalars[dynamics.Q_PUMP] == 0.0
    assert abs(p.joint_sensors()["shoulder"] - shoulder) < 2e-3      # rad: nothing to raise it with
    run(p, loss, 0.5, {"shoulder": 0.6}, t)
    assert p.physics.scalars[dynamics.Q_PUMP] == q
    drop = PlantFaults([Fault(0, "load_drop", "", 0.0, None, {})])
    run(p, drop, 0.01, {})
    assert p.load_kg == pytest.approx(0.0)


def test_a_stuck_spool_stays_put_and_a_slow_one_lags_by_its_time_constant():
    p = plant()
    stuck = PlantFaults([Fault(0, "spool_stuck", "extension", 0.0, 1.0, {})])
    run(p, stuck, 0.9, {"extension": 0.8})
    assert abs(p.spool("extension")) < 0.01
    run(p, stuck, 0.5, {"extension": 0.8}, 0.9)
    assert p.spool("extension") > 0.5                                  # free again after the fault
    slow = PlantFaults([Fault(0, "spool_slow", "extension", 0.0, None, {"tau_s": 0.5})])
    slow.update(plant(), 0.0)
    refs = {"extension": 1.0}
    for k in range(50):                                                  # 0.5 s: one time constant
        out = slow.spool_references(refs, k * 0.01, 0.01)
    assert out["extension"] == pytest.approx(1.0 - math.exp(-1.0), rel=1e-6)
