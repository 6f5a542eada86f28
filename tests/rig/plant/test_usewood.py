"""Villa Escusol's Usewood crane: the parameter set loads as documented and his PI position control of the
two cylinders moves the grapple (2.200, −1.669) → (2.200, −1.400) → (3.000, −1.400) m as his thesis reports."""

import math

import numpy as np
import pytest

from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.model.kinematics import forward, inverse_two_link
from cranehil.rig.plant.crane_plant import CranePlant

from .position_pi import PositionPI

CRANE = load_crane(CRANE_DIR / "usewood.toml")
L3 = CRANE.joint("extension").minimum
TS = 0.02
POINTS = ((0.0, (2.200, -1.669)), (1.0, (2.200, -1.400)), (11.0, (3.000, -1.400)))


def test_the_set_uses_table_3_3_cylinders_a_constant_supply_and_locks_slew_and_extension():
    assert CRANE.joint("shoulder").areas.piston_m2 == pytest.approx(math.pi / 4 * 0.090**2)
    assert CRANE.joint("elbow").areas.piston_m2 == pytest.approx(math.pi / 4 * 0.080**2)
    assert CRANE.supply_pressure_pa == pytest.approx(150e5)
    assert CRANE.joint("slew").locked and CRANE.joint("extension").locked and pytest.approx(1.669) == L3
    # the cylinders stay inside their strokes over the joint ranges (90x40-360 A590, 80x40-420 A650)
    for joint, closed, stroke in (("shoulder", 0.590, 0.360), ("elbow", 0.650, 0.420)):
        spec = CRANE.joint(joint)
        lengths = [spec.geometry.length(q) for q in np.linspace(spec.minimum, spec.maximum, 50)]
        assert closed <= min(lengths) and max(lengths) <= closed + stroke


def test_inverse_two_link_matches_the_forward_kinematics():
    for x, y in ((2.2, -1.669), (2.2, -1.4), (3.0, -1.4), (1.5, 0.5)):
        a, b = inverse_two_link(CRANE.l1_m, L3, x, y)
        assert b < 0
        assert forward(CRANE.l1_m, a, b, L3) == pytest.approx((x, y), abs=1e-9)
    with pytest.raises(ValueError, match="out of reach"):
        inverse_two_link(CRANE.l1_m, L3, 5.0, 0.0)


def run_step_test():
    """VE §4.3.1: step references in the grapple position, PI per cylinder on its length, T_s = 0.02 s."""
    plant = CranePlant(CRANE, tick_s=TS)
    a0, b0 = inverse_two_link(CRANE.l1_m, L3, *POINTS[0][1])
    plant.reset({"slew": 0.0, "shoulder": a0, "elbow": b0, "extension": L3})
    pis = {"shoulder": PositionPI(5.1102, 0.35769, TS), "elbow": PositionPI(6.9067, 0.48344, TS)}
    geometry = {j: CRANE.joint(j).geometry for j in pis}
    rows = []
    for k in range(round(21.0 / TS)):
        t = k * TS
        target = [p for start, p in POINTS if start <= t][-1]
        refs = dict(zip(pis, inverse_two_link(CRANE.l1_m, L3, *target), strict=True))
        q = plant.joint_sensors()
        plant.advance({j: pis[j].update(geometry[j].length(refs[j]) - geometry[j].length(q[j])) for j in pis})
        q = plant.joint_sensors()
        rows.append((t + TS, *plant.tool_centre(), *(geometry[j].length(q[j]) for j in pis)))
    return np.array(rows)


def test_pi_step_response_reproduces_villa_escusol():
    log = run_step_test()
    for (start, point), (end, _) in zip(POINTS[1:], [*POINTS[2:], (21.0, None)], strict=True):
        hold = log[(log[:, 0] > start) & (log[:, 0] <= end)]
        # steady state: the grapple within 2 cm of the point (VE: "approximately 2 cm" in y)
        final = hold[-1]
        assert math.hypot(final[1] - point[0], final[2] - point[1]) < 0.02
        # response under 1.5 s: each cylinder covers 90 % of its step within 1.5 s of the step
        for col in (3, 4):
            before, after = log[log[:, 0] <= start][-1, col], final[col]
            if abs(after - before) < 1e-3:
                continue
            reached = hold[np.abs(hold[:, col] - after) <= 0.1 * abs(after - before)][0, 0]
            assert reached - start < 1.5
    # the first actuator peaks near VE's 0.08 m/s (fig. 4.9)
    first = np.abs(np.diff(log[:, 3])) / TS
    assert 0.06 < first.max() < 0.11
