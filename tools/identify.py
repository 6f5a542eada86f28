"""Frequency identification: impulse tests over a grid of configurations and loads, the lowest natural
frequency from the FFT of the strain signal, next to the model estimate the gain scheduler uses (Münzer §2.5).
The plant tested is the crane as built (`AsBuilt`: a seeded draw of the spread, or none), the estimate is the
data sheet's, as the controller has it: the error column is what identification would tell the controller.

Each test starts the plant at rest at the configuration, kicks both beams
(an initial angular velocity), records the strain gauge for `seconds` at the
rig's 10 ms and takes the lowest clear peak of its windowed, zero-padded
spectrum (parabolic interpolation between bins). Plain computation over the
plant model, one Dask task a test (`tools/batch`); `cranehil identify` prints
the table and can plot it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cranehil.model.crane import CraneSpec
from cranehil.model.structure import estimate_hz
from cranehil.rig.plant.as_built import AsBuilt
from cranehil.rig.plant.crane_plant import CranePlant
from cranehil.rig.plant.dynamics import ALPHA_D, BETA_D
from cranehil.tools.batch import batch, values
from cranehil.tools.envelope import ENVELOPE

if TYPE_CHECKING:
    from distributed import Client

SAMPLE_S = 0.01
BAND_HZ = (0.3, 12.0)   # where the lowest peak is looked for
MIN_RECORD_S = 1.0 / BAND_HZ[0]   # the shortest strain record: one period of the band's lowest frequency


@dataclass(frozen=True)
class Identified:
    shoulder_deg: float
    elbow_deg: float
    extension_m: float
    load_kg: float
    measured_hz: float
    estimate_hz: float

    @property
    def error(self) -> float:
        return self.measured_hz / self.estimate_hz - 1.0


def lowest_peak_hz(signal: np.ndarray, sample_s: float, band_hz: tuple[float, float] = BAND_HZ) -> float:
    """The lowest spectral peak above 10 % of the largest, within `band_hz`."""
    n = len(signal)
    spectrum = np.abs(np.fft.rfft((signal - signal.mean()) * np.hanning(n), 8 * n))
    freqs = np.fft.rfftfreq(8 * n, sample_s)
    spectrum[(freqs < band_hz[0]) | (freqs > band_hz[1])] = 0.0
    top = spectrum.max()
    i = next(i for i in range(1, len(spectrum) - 1)
             if spectrum[i] >= 0.1 * top and spectrum[i] >= spectrum[i - 1] and spectrum[i] >= spectrum[i + 1])
    a, b, c = spectrum[i - 1: i + 2]
    return float(freqs[i] + 0.5 * (a - c) / (a - 2 * b + c) * (freqs[1] - freqs[0]))


def impulse_response_hz(plant: CranePlant, seconds: float = 10.0) -> float:
    """Kick both beams of a plant at rest and identify its lowest frequency from the strain."""
    plant.x[BETA_D] += 0.01
    plant.x[ALPHA_D] += 0.002
    strain = np.empty(round(seconds / SAMPLE_S))
    for k in range(len(strain)):
        plant.advance({})
        strain[k] = plant.strain()
    return lowest_peak_hz(strain, SAMPLE_S)


@dataclass(frozen=True)
class ImpulseTest:
    """One test of the envelope grid, as a worker gets it: the data sheet, the crane as built, the pose and load."""

    crane: CraneSpec
    built: AsBuilt
    shoulder_deg: float
    elbow_deg: float
    extension_m: float
    load_kg: float
    seconds: float


def impulse_test(test: ImpulseTest) -> Identified:
    """Kick the crane as built at rest at the test's pose; its strain's lowest peak next to the data sheet's
    estimate there."""
    q = {"slew": 0.0, "shoulder": math.radians(test.shoulder_deg), "elbow": math.radians(test.elbow_deg),
         "extension": test.extension_m}
    true_crane = test.built.crane(test.crane)
    plant = CranePlant(true_crane, load_kg=test.load_kg, physics=test.built.physics(true_crane))
    plant.reset(q)
    estimate = estimate_hz(test.crane, test.crane.structure, q["shoulder"], q["elbow"], q["extension"],
                           test.load_kg)[0]
    return Identified(test.shoulder_deg, test.elbow_deg, test.extension_m, test.load_kg,
                      impulse_response_hz(plant, test.seconds), estimate)


def identify(crane: CraneSpec, grid: dict[str, tuple] | None = None, seconds: float = 10.0,
             progress: Callable[[], None] | None = None, built: AsBuilt | None = None,
             client: Client | None = None) -> list[Identified]:
    """Impulse tests of `crane` as `built` (None: the data sheet exactly) against the data sheet's estimate, one
    Dask task each (on `client`'s cluster, or on a local one for the call)."""
    grid = grid or ENVELOPE
    built = built or AsBuilt()
    tests = [ImpulseTest(crane, built, a, b, l2, load, seconds) for a, b, l2, load in itertools.product(
        grid["shoulder_deg"], grid["elbow_deg"], grid["extension_m"], grid["load_kg"])]
    outcomes = batch(impulse_test, tests, client=client, progress=(lambda _: progress()) if progress else None)
    return values(outcomes, lambda i: f"the impulse test at shoulder {tests[i].shoulder_deg}°, elbow "
                                      f"{tests[i].elbow_deg}°, {tests[i].extension_m} m, {tests[i].load_kg} kg")


def frequency_scale(rows: list[Identified]) -> float:
    """The factor between measured and estimated frequency that fits every test best (geometric mean)."""
    return float(np.exp(np.mean([math.log(r.measured_hz / r.estimate_hz) for r in rows])))
