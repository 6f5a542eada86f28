"""Factory program: flow map with dead-band compensation, both directions, hysteresis through zero."""

import pytest

from cranehil.dbc.vocabulary import ValveState
from cranehil.firmware_sim.deadband import DeadbandCompensator
from cranehil.firmware_sim.factory_program import FactoryProgram
from cranehil.model.crane import CRANE_DIR, load_crane

JOINT = load_crane(CRANE_DIR / "hmf680.toml").joint("shoulder")


def program():
    return FactoryProgram(DeadbandCompensator(JOINT.flow, JOINT.rated_flow_m3s, on_fraction=0.02))


@pytest.mark.parametrize("pct", [5.0, 25.0, 50.0, 99.0])
def test_spool_gives_the_commanded_flow_in_both_directions(pct):
    p = program()
    extend = p.spool_reference(pct, ValveState.Extend)
    p.reset()
    retract = p.spool_reference(pct, ValveState.Retract)
    assert extend > JOINT.flow.extend.deadband and retract < -JOINT.flow.retract.deadband
    assert JOINT.flow.flow(extend) == pytest.approx(pct / 100 * JOINT.rated_flow_m3s, rel=1e-3)
    assert JOINT.flow.flow(retract) == pytest.approx(-pct / 100 * JOINT.rated_flow_m3s, rel=1e-3)


def test_dead_band_is_jumped_at_the_first_flow():
    p = program()
    spool = p.spool_reference(2.5, ValveState.Extend)
    travel_for_flow = JOINT.flow.extend.spool(0.025 * JOINT.rated_flow_m3s) - JOINT.flow.extend.deadband
    assert spool == pytest.approx(JOINT.flow.extend.deadband + travel_for_flow)
    assert JOINT.flow.flow(JOINT.flow.extend.deadband) == 0.0 < JOINT.flow.flow(spool)


def test_block_and_full_flow():
    p = program()
    assert p.spool_reference(80.0, ValveState.Blocked) == 0.0
    assert p.spool_reference(100.0, ValveState.Extend) == pytest.approx(1.0)


def test_hysteresis_on_a_reference_crossing_zero():
    p = program()
    # a demand dithering around zero below the on-threshold never opens the spool
    assert [p.spool_reference(1.0, s) for s in (ValveState.Extend, ValveState.Retract) * 5] == [0.0] * 10
    # once open, the spool stays open down to half the threshold, then closes
    assert p.spool_reference(3.0, ValveState.Extend) > 0
    assert p.spool_reference(1.5, ValveState.Extend) > 0
    assert p.spool_reference(0.5, ValveState.Extend) == 0.0
    # a sweep from +5 % to -5 % goes through a closed spool, never straight from one edge to the other
    sweep = [p.spool_reference(abs(q), ValveState.Extend if q > 0 else ValveState.Retract) for q in range(5, -6, -1)]
    signs = [(s > 0) - (s < 0) for s in sweep]
    assert signs == [1, 1, 1, 1, 0, 0, 0, 0, -1, -1, -1]
