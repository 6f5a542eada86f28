"""Dynamic behaviour: the strain FFT against the §2.5 estimate over the envelope, the flow limit, the over-centre
valve's oscillation and its cure, energy bookkeeping, speed of the compiled model's steps."""

import itertools
import math

import numpy as np
import pytest

from cranehil.firmware_sim.damping import DampingGains, DampingUnit
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.model.structure import estimate_hz
from cranehil.rig.plant.crane_plant import CranePlant
from cranehil.rig.plant.dynamics import CUSHION_L, EXT, HYD_OVERCENTRE, PAY_VX
from cranehil.tools.identify import impulse_response_hz

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
STRUCTURE = CRANE.structure


@pytest.mark.slow
def test_strain_fft_matches_the_estimate_within_10_percent_over_the_envelope():
    rows = []
    for a, b, l2, load in itertools.product((-10, 20, 50, 80), (-20, -65, -110, -150), (2.0, 4.5, 7.0), (0, 200, 400)):
        plant = CranePlant(CRANE, load_kg=load)
        q = {"slew": 0.0, "shoulder": math.radians(a), "elbow": math.radians(b), "extension": l2}
        plant.reset(q)
        estimate = estimate_hz(CRANE, STRUCTURE, q["shoulder"], q["elbow"], l2, load)[0]
        rows.append((estimate, impulse_response_hz(plant)))
    errors = [abs(f / e - 1) for e, f in rows]
    assert max(errors) < 0.10
    measured = sorted(f for _, f in rows)
    # the thesis measured 0.95..3.8 Hz; over the whole envelope the 5 %..95 % range stays near it
    assert measured[len(measured) // 20] > 0.8 and measured[-len(measured) // 20] < 5.0
    assert measured[0] > 0.5 and measured[-1] < 7.0


def test_flow_limit_the_most_loaded_cylinder_stalls_first():
    plant = CranePlant(CRANE, load_kg=400)
    plant.reset({"slew": 0.0, "shoulder": 0.3, "elbow": -0.9, "extension": 5.0})
    for _ in range(100):
        plant.advance({"shoulder": 1.0, "elbow": 1.0, "extension": 1.0})  # 3 x 25 L/min against a 30 L/min pump
    joints = ("shoulder", "elbow", "extension")
    load_pressure = {j: plant.pressures(j)[0] for j in joints}
    share = {j: plant.valve_flow(j) / CRANE.joint(j).rated_flow_m3s for j in joints}
    order = sorted(joints, key=lambda j: -load_pressure[j])
    assert [share[j] for j in order] == sorted(share.values())  # more load, less flow
    assert share[order[0]] < 0.05  # the most loaded section stalls
    assert sum(plant.valve_flow(j) for j in joints) == pytest.approx(CRANE.pump_flow_m3s, rel=0.01)
    alone = CranePlant(CRANE, load_kg=400)
    alone.reset({"slew": 0.0, "shoulder": 0.3, "elbow": -0.9, "extension": 5.0})
    for _ in range(100):
        alone.advance({"shoulder": 1.0})
    assert alone.valve_flow("shoulder") == pytest.approx(CRANE.joint("shoulder").rated_flow_m3s, rel=0.01)


def lowering_oscillation_bar(gain, tau_s):
    """Oscillation (bar, detrended std) of the elbow's load pressure while lowering 400 kg at a fixed spool."""
    plant = CranePlant(CRANE, load_kg=400)
    plant.reset({"slew": 0.0, "shoulder": 0.6, "elbow": -0.6, "extension": 5.0})
    damping = DampingUnit(0.01, retract=DampingGains(gain, tau_s))
    pressures = []
    for k in range(800):
        p = plant.pressures("elbow")[0]
        u = -0.5 + damping.output(p, -1) if k >= 50 else 0.0
        plant.advance({"elbow": u})
        pressures.append(p / 1e5)
    tail = np.array(pressures[-200:])
    t = np.arange(len(tail))
    return float(np.std(tail - np.polyval(np.polyfit(t, tail, 2), t)))


def test_lowering_through_the_over_centre_valve_oscillates_and_pressure_feedback_settles_it():
    undamped = lowering_oscillation_bar(0.0, 0.1)
    damped = lowering_oscillation_bar(8e-8, 0.1)  # high-pass pressure feedback, 8e-8 per Pa (0.8 % per bar)
    assert undamped > 10.0
    assert damped < 0.15 * undamped


def test_energy_bookkeeping():
    plant = CranePlant(CRANE, load_kg=400)
    plant.reset({"slew": 0.0, "shoulder": 0.3, "elbow": -0.9, "extension": 4.0})
    y0 = plant.tool_centre()[1]
    for _ in range(300):
        plant.advance({"elbow": 0.7})
    lift = plant.tool_centre()[1] - y0
    potential = 400 * 9.81 * lift  # the load alone; the beams rise too
    assert lift > 0.2
    assert plant.actuator_energy_j > potential
    assert plant.pump_energy_j > plant.actuator_energy_j
    # a fixed pump pushes its whole flow at the pump pressure: ∫ p Q dt with p ≥ the load pressure
    assert plant.pump_energy_j > 3.0 * CRANE.pump_flow_m3s * 50e5


def test_same_seed_same_sensors_and_offsets_applied():
    from cranehil.dbc.codec import machine_codec, rig_codec
    from cranehil.rig.plant.plant_node import PlantNode

    codecs = {"machine": machine_codec(), "rig": rig_codec()}
    pose = {"slew": 0.0, "shoulder": 0.4, "elbow": -0.8, "extension": 4.0}
    a, b, c = (PlantNode(CRANE, codecs, pose, seed) for seed in (5, 5, 6))
    for node in (a, b, c):
        for k in range(50):
            node.step(k * 0.01)
    assert a._measured == b._measured and a._measured != c._measured
    offsets = a.plant.physics.sensors.offsets
    true = a.plant.joint_sensors()
    for i, joint in enumerate(("slew", "shoulder", "elbow")):
        assert a._measured[joint] == pytest.approx(true[joint] + offsets[i], abs=1e-3)


def test_a_payload_on_a_rope_hangs_like_the_rigid_one_and_swings_at_the_pendulum_frequency():
    pose = {"slew": 0.0, "shoulder": 0.4, "elbow": -0.9, "extension": 5.0}
    rigid, hanging = CranePlant(CRANE, load_kg=300), CranePlant(CRANE, load_kg=300, rope_m=3.0)
    rigid.reset(pose)
    hanging.reset(pose)
    for plant in (rigid, hanging):
        for _ in range(50):
            plant.advance({})
    assert hanging.pressures("elbow")[0] == pytest.approx(rigid.pressures("elbow")[0], rel=0.01)
    tip, load = hanging.tool_centre(), hanging.payload()
    assert load[0] == pytest.approx(tip[0], abs=1e-3) and tip[1] - load[1] == pytest.approx(3.0, abs=0.01)
    hanging.x[PAY_VX] = 0.3  # a push
    n = 3000
    swing = np.empty(n)
    strain = np.empty(n)
    for k in range(n):
        hanging.advance({})
        swing[k] = hanging.payload()[0] - hanging.tool_centre()[0]
        strain[k] = hanging.strain()
    spectrum = np.abs(np.fft.rfft((swing - swing.mean()) * np.hanning(n), 8 * n))
    freqs = np.fft.rfftfreq(8 * n, 0.01)
    assert freqs[np.argmax(spectrum)] == pytest.approx(math.sqrt(9.81 / 3.0) / (2 * math.pi), rel=0.03)
    assert 0.15 < np.max(np.abs(swing)) < 0.3          # ≈ v/ω = 0.3 / 1.81 m
    assert np.ptp(strain[500:]) > 0.02 * abs(strain.mean())  # the swing shows in the beam torque


def test_the_two_direction_holding_valve_keeps_an_overrunning_telescope_under_control():
    """Boom pointing down: the load pulls the telescope out. Extending through the regenerative circuit, the
    rod-side holding valve (piloted from the piston side) keeps the circuit pressurised; without it the load
    lurches out when the spool opens and the piston side falls towards cavitation."""
    def extend(with_valve):
        plant = CranePlant(CRANE, load_kg=400)
        plant.physics.hyd[3, HYD_OVERCENTRE] = float(with_valve)
        plant.reset({"slew": 0.0, "shoulder": 0.3, "elbow": -1.6, "extension": 3.0})
        plant.advance({"extension": 0.0}, duration_s=0.5)
        speeds, pa = [], []
        for _ in range(200):
            x0 = plant.x[EXT]
            plant.advance({"extension": 0.5})
            speeds.append((plant.x[EXT] - x0) / 0.01)
            pa.append(plant.pressures("extension")[0])
        return max(speeds), min(pa[100:])
    metered = CRANE.joint("extension").flow.flow(0.5) / CRANE.joint("extension").areas.extend_m2
    held_speed, held_pa = extend(True)
    free_speed, free_pa = extend(False)
    assert free_speed > 2.0 * metered and free_pa < 3e5
    assert held_speed < 0.75 * free_speed and held_pa > 15e5


def test_end_cushions_slow_the_cylinder_before_its_end_stop():
    def run_to_the_end(cushions):
        """(free speed, speed on reaching the end stop) of the telescope extending at full spool (m/s)."""
        plant = CranePlant(CRANE, load_kg=0)
        if not cushions:
            plant.physics.scalars[CUSHION_L] = 0.0
        plant.reset({"slew": 0.0, "shoulder": 0.6, "elbow": -0.6, "extension": 6.7})
        end = CRANE.joint("extension").maximum
        free = speed = 0.0
        for _ in range(400):
            before = plant.x[EXT]
            plant.advance({"extension": 1.0})
            if plant.x[EXT] >= end:
                return free, speed
            speed = (plant.x[EXT] - before) / 0.01
            if end - plant.x[EXT] > 0.05:
                free = max(free, speed)
        raise AssertionError("the telescope never reached its end stop")
    free, impact = run_to_the_end(True)
    free_off, impact_off = run_to_the_end(False)
    assert free == pytest.approx(free_off, rel=0.02)
    assert impact < 0.4 * free
    assert impact_off > 0.8 * free_off
