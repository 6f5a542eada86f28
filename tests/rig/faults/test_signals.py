"""Sensor faults on the values the plant sends: each kind's arithmetic (stuck at its start, offset, drift from the
fault's start, seeded noise of the given spread, a broken wire's voltage, silence), clamped to the DBC range."""

import numpy as np
import pytest

from cranehil.dbc.codec import bus_codecs
from cranehil.rig.faults.signals import SignalFaults
from cranehil.rig.faults.spec import Fault

CODECS = bus_codecs()


def faults(kind: str, target: str = "ElbowAngle.ElbowAngle", **params) -> SignalFaults:
    return SignalFaults([Fault(0, kind, target, 1.0, 2.0, params)], CODECS, seed=1)


def angle(f: SignalFaults, value: float, now: float) -> float:
    return f.apply("machine", "ElbowAngle", {"ElbowAngle": value, "SensorStatus": 0}, now)["ElbowAngle"]


def test_stuck_holds_the_reading_at_the_faults_start_and_lets_go_at_its_end():
    f = faults("sensor_stuck", value=float("nan"))
    assert angle(f, -0.5, 0.99) == -0.5
    assert angle(f, -0.6, 1.0) == -0.6 and angle(f, -0.9, 2.5) == -0.6
    assert angle(f, -1.0, 3.0) == -1.0
    assert angle(faults("sensor_stuck", value=0.25), -0.9, 1.5) == 0.25


def test_offset_and_drift():
    assert angle(faults("sensor_offset", value=0.05), -0.5, 1.5) == pytest.approx(-0.45)
    drift = faults("sensor_drift", rate_per_s=0.02)
    assert angle(drift, -0.5, 1.0) == pytest.approx(-0.5)
    assert angle(drift, -0.5, 2.5) == pytest.approx(-0.47)


def test_noise_has_the_spread_asked_for_and_is_seeded():
    f = faults("sensor_noise", std=0.01)
    samples = np.array([angle(f, 0.0, 1.0 + i * 1e-4) for i in range(4000)])
    assert abs(samples.mean()) < 0.001 and samples.std() == pytest.approx(0.01, rel=0.05)
    again = faults("sensor_noise", std=0.01)   # the same seed: the same noise
    assert [angle(again, 0.0, 1.0 + i * 1e-4) for i in range(10)] == list(samples[:10])


def test_a_wire_break_reads_the_open_circuit_voltage_and_a_silent_sensor_sends_nothing():
    f = faults("wire_break", target="ValveInputs_2.AnalogInput2", volts=0.0)
    values = {"SpoolPosition": 0.1, "AnalogInput1": 2.5, "AnalogInput2": 2.7}
    out = f.apply("rig", "ValveInputs_2", values, 1.5)
    assert out == {"SpoolPosition": 0.1, "AnalogInput1": 2.5, "AnalogInput2": 0.0}
    assert values["AnalogInput2"] == 2.7   # the plant's own values are left alone
    assert f.apply("rig", "ValveInputs_2", values, 0.5) is values
    silent = faults("sensor_silent", target="ElbowAngle")
    assert silent.apply("machine", "ElbowAngle", {"ElbowAngle": 0.1, "SensorStatus": 0}, 1.5) is None


def test_values_stay_inside_the_signals_dbc_range():
    assert angle(faults("sensor_offset", value=100.0), 0.0, 1.5) == pytest.approx(3.2)   # ElbowAngle [-3.2, 3.2]
