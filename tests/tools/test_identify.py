"""Frequency identification: a known oscillation is found by the peak picker; the command's table over a small
grid stays within 10 % of the estimate, and it writes its plot."""

import json
import math

import numpy as np
import pytest

from cranehil.cli import main
from cranehil.tools.identify import lowest_peak_hz


def test_the_lowest_clear_peak_is_found_between_bins():
    t = np.arange(1000) * 0.01
    signal = np.exp(-0.05 * t) * np.sin(2 * math.pi * 1.37 * t) + 0.3 * np.sin(2 * math.pi * 4.1 * t)
    assert lowest_peak_hz(signal, 0.01) == pytest.approx(1.37, abs=0.01)
    assert lowest_peak_hz(signal + 5.0, 0.01) == pytest.approx(1.37, abs=0.01)   # a DC offset is removed


def test_the_command_over_a_small_grid(tmp_path, capsys):
    plot = tmp_path / "f.png"
    assert main(["identify", "--shoulder-deg", "20", "--elbow-deg", "-65", "--extension-m", "2.0,7.0",
                 "--load-kg", "0,400", "--json", "--plot", str(plot)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 4 and all(abs(r["error"]) < 0.10 for r in rows)
    by = {(r["extension_m"], r["load_kg"]): r["measured_hz"] for r in rows}
    assert by[(7.0, 400)] < by[(2.0, 400)] and by[(2.0, 400)] < by[(2.0, 0)]   # longer, heavier: lower
    assert plot.stat().st_size > 5000 and plot.read_bytes()[:4] == b"\x89PNG"
