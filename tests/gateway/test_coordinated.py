"""The coordinated law on its own: the joint rates it resolves move the tool centre as asked (checked through the
forward kinematics, differentiated here), its ramp takes the velocity up gradually, its tool-centre reference
integrates the ramped velocity, and a pump too small for the demand scales every joint's rate by one factor."""

import dataclasses
import itertools
import math

import pytest

from cranehil.dbc.vocabulary import Strategy
from cranehil.gateway.coordinated import CoordinatedInputs, CoordinatedLaw
from cranehil.gateway.joint_loop import JointLoop
from cranehil.model.crane import CRANE_DIR, JOINTS, load_crane
from cranehil.model.kinematics import forward

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
Q = {"slew": 0.0, "shoulder": 0.6, "elbow": -1.2, "extension": 1.0}
DT_S = 0.02


def law(crane=CRANE):
    """The law over joint loops without feedback (the crane here does not move: a PI would wind its error up)."""
    return CoordinatedLaw(crane, DT_S, {j: JointLoop(crane.joint(j), 0.0, 0.0) for j in JOINTS}, max_accel_m_s2=0.5)


def inputs(target, strategy=Strategy.MinNormJoint, ramp_time_s=0.5):
    return CoordinatedInputs(dict(Q), target, 0.0, 0.0, strategy, None, 0.0, ramp_time_s)


def tool_velocity(rates):
    """d(x, y)/dt of the forward kinematics along `rates`, by a central difference."""
    h = 1e-6
    ahead = forward(CRANE.l1_m, *(Q[j] + h * rates[j] for j in ("shoulder", "elbow", "extension")))
    behind = forward(CRANE.l1_m, *(Q[j] - h * rates[j] for j in ("shoulder", "elbow", "extension")))
    return ((ahead[0] - behind[0]) / (2 * h), (ahead[1] - behind[1]) / (2 * h))


@pytest.mark.parametrize("strategy", [Strategy.ElbowExtension, Strategy.MinNormJoint, Strategy.MinNormActuator])
def test_the_resolved_rates_move_the_tool_centre_as_the_ramped_velocity(strategy):
    coordinated = law()
    speeds = []
    for _ in range(40):
        rates, commands = coordinated.step(inputs((0.1, -0.05), strategy))
        speeds.append(math.hypot(coordinated.ramp.vx, coordinated.ramp.vy))
    assert speeds[0] < 0.02 and speeds[-1] == pytest.approx(math.hypot(0.1, 0.05), rel=1e-6)   # ramped up
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(speeds))
    vx, vy = tool_velocity(rates)
    assert (vx, vy) == pytest.approx((0.1, -0.05), abs=1e-6) and coordinated.sharing == 1.0
    assert coordinated.strategy == strategy and set(commands) == set(JOINTS)


def test_the_tool_centre_reference_integrates_the_ramped_velocity_from_where_the_crane_is():
    coordinated = law()
    start = forward(CRANE.l1_m, Q["shoulder"], Q["elbow"], Q["extension"])
    travelled = [0.0, 0.0]
    for _ in range(25):
        coordinated.step(inputs((0.0, 0.1)))
        travelled[1] += coordinated.ramp.vy * coordinated.sharing * DT_S   # what the joints were given
    assert coordinated.tool_ref == pytest.approx((start[0], start[1] + travelled[1]), abs=1e-12)
    coordinated.reset()
    assert coordinated.tool_ref is None and coordinated.at_rest


def test_a_small_pump_scales_every_joint_by_one_factor():
    small = dataclasses.replace(CRANE, pump_flow_m3s=CRANE.joint("elbow").rated_flow_m3s * 0.2)
    full, shared = law(), law(small)
    start = forward(CRANE.l1_m, Q["shoulder"], Q["elbow"], Q["extension"])
    moved = [0.0, 0.0]   # where the shared joint rates take the tool centre, through the kinematics
    for _ in range(60):
        want, _ = full.step(inputs((0.03, 0.0), Strategy.ElbowExtension, ramp_time_s=0.1))
        got, _ = shared.step(inputs((0.03, 0.0), Strategy.ElbowExtension, ramp_time_s=0.1))
        moved = [m + v * DT_S for m, v in zip(moved, tool_velocity(got), strict=True)]
    assert 0.0 < shared.sharing < 1.0 and full.sharing == 1.0
    assert shared.tool_ref == pytest.approx((start[0] + moved[0], start[1] + moved[1]), abs=1e-6)   # scaled too
    for j in ("shoulder", "elbow", "extension"):
        assert got[j] == pytest.approx(want[j] * shared.sharing, rel=1e-9)
