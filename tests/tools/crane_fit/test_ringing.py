"""The springs' least squares (`ringing.fit_springs`) on a stand-in plant whose lowest frequency goes as
beams^a(L)·oil^b(L), with the shares a and b of the rig's plant at the plan's two extension lengths (measured
with identify's impulse test: beams 0.144 and oil 0.342 at 3.5 m, 0.227 and 0.254 at 5.7 m, interpolated in L):
the scales it is given back, and every reason it gives for not identifying them. No simulation, no cluster."""

import numpy as np
import pytest

from cranehil.model.crane import load_crane
from cranehil.tools.crane_fit import ringing
from cranehil.tools.crane_fit.ringing import Ringing, fit_springs

HMF680 = load_crane("hmf680")
SHEET_HZ = 2.5


def shares(length_m: float, collinear: bool = False) -> tuple[float, float]:
    """d ln f / d ln k of the beams and of the oil at an extension length (collinear: the same ratio at every
    length, so no set of releases could tell them apart)."""
    t = (length_m - 3.5) / 2.2
    beams, oil = 0.144 + t * (0.227 - 0.144), 0.342 + t * (0.254 - 0.342)
    return (0.4 * oil, oil) if collinear else (beams, oil)


class StandIn:
    """Takes KickedPlant's place: the frequency at each release's length for each (beams, oil) trial."""

    collinear = False

    def __init__(self, crane, events, mass_scale, payload_kg, client):
        self.events = events

    def frequencies_hz(self, scales):
        return np.array([[SHEET_HZ * beams ** a * oil ** b
                          for a, b in (shares(r.extension_m, self.collinear) for r in self.events)]
                         for beams, oil in scales])


def releases(beams: float, oil: float, lengths_m: list[float], noise: float = 0.0,
             collinear: bool = False) -> list[Ringing]:
    """Releases of a crane with these scales at these lengths, ln f off by `noise` (seeded, normal)."""
    rng = np.random.default_rng(5)
    out = []
    for length in lengths_m:
        a, b = shares(length, collinear)
        hz = SHEET_HZ * beams ** a * oil ** b * np.exp(noise * rng.standard_normal())
        out.append(Ringing(0.4, -1.2, length, float(hz), 0.02))
    return out


@pytest.fixture
def stand_in(monkeypatch):
    monkeypatch.setattr(ringing, "KickedPlant", StandIn)
    monkeypatch.setattr(StandIn, "collinear", False)
    return StandIn


PLAN_LENGTHS = [3.5, 3.5, 3.5, 3.75, 5.7, 5.7, 5.7, 6.0]


@pytest.mark.parametrize("beams, oil", [(1.1, 0.8), (0.9, 1.15), (1.0, 1.0)])
def test_the_scales_it_was_given_come_back(stand_in, beams, oil):
    """With the scatter of the plan's releases (0.2 % in frequency), each scale within 3 % (the sheet itself
    included: a crane at its data sheet converges too)."""
    springs = fit_springs(HMF680, releases(beams, oil, PLAN_LENGTHS, noise=0.002), 1.0, 0.0, None)
    assert springs.beams.identified and springs.oil.identified, springs
    assert springs.beams.value == pytest.approx(beams, rel=0.03)
    assert springs.oil.value == pytest.approx(oil, rel=0.03)
    assert 0 < springs.beams.sigma < 0.05 and 0 < springs.oil.sigma < 0.05


def test_three_releases_are_too_few(stand_in):
    springs = fit_springs(HMF680, releases(1.1, 0.8, [3.5, 4.5, 5.7]), 1.0, 0.0, None)
    assert not springs.beams.identified and not springs.oil.identified
    assert "3 release(s) that rang" in springs.oil.note


def test_releases_at_one_length_cannot_tell_beams_from_oil(stand_in):
    springs = fit_springs(HMF680, releases(1.1, 0.8, [3.5, 3.6, 3.8, 4.2]), 1.0, 0.0, None)
    assert not springs.beams.identified and "1 m apart are needed" in springs.beams.note


def test_shares_in_the_same_ratio_everywhere_are_ill_conditioned(stand_in):
    stand_in.collinear = True
    springs = fit_springs(HMF680, releases(1.1, 0.8, PLAN_LENGTHS, noise=0.002, collinear=True), 1.0, 0.0, None)
    assert not springs.beams.identified and "do not tell the beams from the oil" in springs.beams.note


def test_a_crane_beyond_the_scales_range_is_not_fitted_to_the_bound(stand_in):
    """Beams 3.5 times the sheet's (the range ends at 3), the oil softer so that no release is an outlier."""
    springs = fit_springs(HMF680, releases(3.5, 0.8, PLAN_LENGTHS), 1.0, 0.0, None)
    assert not springs.beams.identified and "took the beams to a bound" in springs.beams.note, springs
