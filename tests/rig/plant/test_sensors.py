"""The sensor model against its parameters: gain and offset exactly, seeded noise of the given spread, readings
on the resolution's grid."""

import numpy as np
import pytest

from cranehil.rig.plant.sensors import BLOCK, Noise, SensorModel


def test_gain_and_offset_without_noise_are_exact():
    assert SensorModel(offset=0.01, gain=1.02).measure(0.5, Noise(np.random.default_rng(0))) == pytest.approx(0.52)


def test_noise_has_its_standard_deviation_and_a_seed_repeats_it():
    model = SensorModel(noise_std=2e-4)
    samples = np.array([model.measure(1.0, noise) for noise in [Noise(np.random.default_rng(7))] for _ in range(20000)])
    assert samples.mean() == pytest.approx(1.0, abs=1e-5) and samples.std() == pytest.approx(2e-4, rel=0.03)
    again = Noise(np.random.default_rng(7))
    assert [model.measure(1.0, again) for _ in range(5)] == list(samples[:5])


def test_block_drawn_noise_is_the_generators_draws_one_by_one():
    noise, rng = Noise(np.random.default_rng(11)), np.random.default_rng(11)
    drawn = [noise.standard_normal() for _ in range(3 * BLOCK + 5)]   # across blocks
    assert drawn == [float(rng.normal(0.0, 1.0)) for _ in range(3 * BLOCK + 5)]


def test_readings_sit_on_the_resolution_grid():
    model = SensorModel(noise_std=1e-3, resolution=5e-5)
    noise = Noise(np.random.default_rng(3))
    steps = np.array([model.measure(0.3, noise) for _ in range(1000)]) / 5e-5
    assert np.allclose(steps, np.round(steps), atol=1e-6)
    assert SensorModel(resolution=0.1).measure(0.26, noise) == pytest.approx(0.3)
