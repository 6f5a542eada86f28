"""Gain scheduling: the fits reproduce their tables (the thesis's; the elbow's tuned on this rig), and the
controller sends the scheduled gains."""

import math

import pytest

from cranehil.gateway.gain_schedule import (
    ELBOW,
    PRESSURE_LOOP_SHARE,
    SHOULDER_LOWERING,
    SHOULDER_RAISING,
    DampingSchedule,
    Fit,
    FrequencyFilter,
    pressure_loop_cap,
)
from cranehil.model.structure import chamber_volumes, estimate_hz

from .test_controller_node import (
    CODECS,
    CRANE,
    NEVER,
    POSE,
    LocalRunner,
    Node,
    Operator,
    Sensors,
    Valves,
    coordinated_until,
    private_ports,
)


@pytest.mark.parametrize(("table", "rel"), [(SHOULDER_RAISING, 0.05), (SHOULDER_LOWERING, 0.05), (ELBOW, 1e-6)])
def test_second_order_fits_reproduce_the_table_points(table, rel):
    fit = Fit.of(table)
    for f, tau, k in table:
        got_tau, got_k = fit(f)
        assert got_tau == pytest.approx(tau, rel=rel)
        assert got_k == pytest.approx(k, rel=rel)


def test_outside_the_table_the_schedule_holds_its_end_values():
    fit = Fit.of(SHOULDER_RAISING)
    assert fit(10.0) == fit(3.79) and fit(0.2) == fit(1.163)


def test_more_flexible_means_more_damping_gain_and_a_longer_filter():
    s = DampingSchedule(4.17e-4)
    stiff, soft = s.shoulder(3.5, raising=True), s.shoulder(1.2, raising=True)
    assert soft[0] > stiff[0] and soft[1] > stiff[1]
    assert s.elbow_gains(1.0)[1] > s.elbow_gains(2.7)[1]


def test_the_frequency_filter_is_at_least_five_periods_slow():
    flt = FrequencyFilter()
    flt.update(2.0, 0.02)
    for _ in range(50):  # one second; the slower mode (1 Hz) sets the time constant: five periods, 5 s
        value = flt.update(1.0, 0.02)
    assert value == pytest.approx(1.0 + math.exp(-1.0 / 5.0), abs=0.01)


class Settings(Node):
    """The operator's settings (from the operator's address: the controller takes them from nobody else)."""

    def __init__(self):
        super().__init__("Settings", CODECS, CODECS["machine"].node_addresses["Operator"])
        self.every("machine", "OperatorSettings", lambda now: {
            "LoadMass": 200.0, "Strategy": 0, "DeflectionCompensation": 0, "GainScheduling": 1, "ValveProgram": 0})
        shoulder = CRANE.joint("shoulder").valve_number
        self.damping = []
        self.subscribe("machine", f"ValveDamping_{shoulder}", handler=lambda d, now: self.damping.append(d.values))


def _run(pose=None):
    from cranehil.gateway.controller_node import ControllerNode

    ctrl = ControllerNode(CRANE, CODECS)
    settings = Settings()
    LocalRunner([Sensors(pose=pose), Valves(), Operator(coordinated_until(NEVER)), settings, ctrl], private_ports(),
                0.01).run_in_process(3.0)
    return ctrl, settings


def _shoulder_cap(angle: float, raising: bool) -> float:
    s, spec = CRANE.structure, CRANE.joint("shoulder")
    slope = spec.flow.slope((1 if raising else -1) * 0.5 * spec.rated_flow_m3s)
    return pressure_loop_cap(CRANE.valve_dynamics.natural_frequency_rad_s, slope,
                             chamber_volumes(CRANE, s, "shoulder", angle)[0] / s.bulk_modulus_pa)


def test_the_shoulder_gain_is_capped_only_where_the_piston_side_holds_little_oil():
    schedule = DampingSchedule(CRANE.joint("shoulder").rated_flow_m3s)
    table_max = schedule.shoulder(1.0, raising=True)[0]
    retracted, mid = _shoulder_cap(math.radians(-10), True), _shoulder_cap(math.radians(40), True)
    assert retracted < table_max < mid
    assert schedule.shoulder(1.0, True, cap=retracted)[0] == retracted
    # the loop K·f'/C at the cap is PRESSURE_LOOP_SHARE of the spool's bandwidth
    spec = CRANE.joint("shoulder")
    c = chamber_volumes(CRANE, CRANE.structure, "shoulder", math.radians(-10))[0] / \
        CRANE.structure.bulk_modulus_pa
    assert retracted * spec.flow.slope(0.5 * spec.rated_flow_m3s) / c == pytest.approx(
        PRESSURE_LOOP_SHARE * CRANE.valve_dynamics.natural_frequency_rad_s)


def test_folded_down_the_controller_sends_the_capped_shoulder_gain():
    pose = {"SlewAngle": 0.0, "ShoulderAngle": math.radians(-10), "ElbowAngle": math.radians(-150),
            "ExtensionLength": 7.0}
    _, settings = _run(pose)
    raising = [d for d in settings.damping if d["Direction"] == 0][-1]
    assert raising["DampGain"] == pytest.approx(_shoulder_cap(pose["ShoulderAngle"], True), rel=0.01)


def test_controller_sends_the_scheduled_shoulder_damping_for_the_estimated_frequency():
    ctrl, settings = _run()
    f = estimate_hz(CRANE, CRANE.structure, POSE["ShoulderAngle"], POSE["ElbowAngle"],
                    POSE["ExtensionLength"], 200.0)[0]
    assert ctrl.natural_frequency_hz == pytest.approx(f, rel=0.01)
    schedule = DampingSchedule(CRANE.joint("shoulder").rated_flow_m3s)
    raising = [d for d in settings.damping if d["Direction"] == 0][-1]
    lowering = [d for d in settings.damping if d["Direction"] == 1][-1]
    assert raising["DampGain"] == pytest.approx(schedule.shoulder(f, True)[0], rel=1e-3)
    assert lowering["DampTau"] == pytest.approx(schedule.shoulder(f, False)[1], abs=1e-3)
