"""The damping unit's filter: frequency response of −K·τs/(τs+1) and the direction switch."""

import math

import numpy as np
import pytest

from cranehil.firmware_sim.damping import DampingGains, DampingUnit

T = 0.01


def response(unit, freq_hz, direction=1, cycles=40):
    """Gain and phase of the unit's output against a sine force input, by least squares over whole cycles."""
    n = round(cycles / freq_hz / T)
    t = np.arange(n) * T
    x = np.sin(2 * math.pi * freq_hz * t)
    y = np.array([unit.output(v, direction) for v in x])
    keep = t > t[-1] / 2  # past the start-up transient
    basis = np.column_stack([np.sin(2 * math.pi * freq_hz * t[keep]), np.cos(2 * math.pi * freq_hz * t[keep])])
    a, b = np.linalg.lstsq(basis, y[keep], rcond=None)[0]
    return math.hypot(a, b), math.atan2(b, a)


@pytest.mark.parametrize("freq_hz", [0.2, 0.5, 1.0, 2.0, 4.0])
@pytest.mark.parametrize("tau_s", [0.05, 0.3])
def test_matches_the_continuous_high_pass_up_to_a_few_hz(freq_hz, tau_s):
    gain = 0.02
    unit = DampingUnit(T, extend=DampingGains(gain, tau_s))
    magnitude, phase = response(unit, freq_hz)
    w = 2 * math.pi * freq_hz
    h = -gain * (1j * w * tau_s) / (1j * w * tau_s + 1)
    # Tustin warps frequency by tan(wT/2)/(wT/2): under 1.7 % at 4 Hz and 100 Hz sampling
    assert magnitude == pytest.approx(abs(h), rel=0.02)
    assert math.remainder(phase - np.angle(h), 2 * math.pi) == pytest.approx(0.0, abs=0.03)


def test_pressure_feedback_below_the_break_and_derivative_feedback_above():
    # break far above the signal: output ∝ derivative (90° lead); far below: ∝ the signal itself
    _, phase_derivative = response(DampingUnit(T, extend=DampingGains(1.0, 0.01)), 0.5)
    _, phase_proportional = response(DampingUnit(T, extend=DampingGains(1.0, 5.0)), 2.0)
    assert math.remainder(phase_derivative - (-math.pi / 2), 2 * math.pi) == pytest.approx(0.0, abs=0.05)
    assert math.remainder(phase_proportional - math.pi, 2 * math.pi) == pytest.approx(0.0, abs=0.05)


def test_each_direction_has_its_own_gain_and_zero_gain_is_off():
    unit = DampingUnit(T, extend=DampingGains(0.0, 0.1), retract=DampingGains(0.5, 0.1))
    assert response(unit, 1.0, direction=1)[0] == 0.0
    unit.reset()
    assert response(unit, 1.0, direction=-1)[0] > 0.1
