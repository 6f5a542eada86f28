"""Joint velocity program tracking a ramp on the plant; spool monitoring; address-claim contention."""

import math

import pytest

from cranehil.dbc import dm1
from cranehil.dbc.vocabulary import Fmi, ValveMode
from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.rig.plant.plant_node import PlantNode
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS, private_ports

from .valve_rig import CRANE, make_valve

START = {"slew": 0.0, "shoulder": 0.5, "elbow": -0.8, "extension": 3.0}


class Reference(Node):
    """Sends the elbow valve a joint velocity reference: a ramp up to `peak` and back to zero."""

    def __init__(self, valve_number, peak, ramp_s, hold_s):
        super().__init__("Controller", CODECS, 0x20)
        self.peak, self.ramp_s, self.hold_s = peak, ramp_s, hold_s
        self.position_ref = START["elbow"]
        self.trace = []
        self.every("machine", f"JointVelocityReference_{valve_number}", self.command)

    def rate(self, now):
        t = now - 0.5
        if t < 0:
            return 0.0
        if t < self.ramp_s:
            return self.peak * t / self.ramp_s
        if t < self.ramp_s + self.hold_s:
            return self.peak
        if t < 2 * self.ramp_s + self.hold_s:
            return self.peak * (2 * self.ramp_s + self.hold_s - t) / self.ramp_s
        return 0.0

    def command(self, now):
        rate = self.rate(now)
        self.position_ref += rate * 0.02
        return {"JointVelocityRef": rate, "RefMode": 1}


def test_joint_velocity_program_tracks_a_ramp_on_the_plant():
    valve = make_valve(joint="elbow", number=2)
    valve.params.values["ActiveProgram"] = 1
    valve._apply_parameters()
    plant = PlantNode(CRANE, CODECS, START, seed=3)
    ref = Reference(2, peak=0.05, ramp_s=1.0, hold_s=2.0)
    errors = []

    def sample():
        if plant.now > 0.6:
            errors.append(plant.plant.joint_sensors()["elbow"] - ref.position_ref)
        return False

    LocalRunner([ref, valve, plant], private_ports(), 0.01, clock_node=Node("RigClock", CODECS)).run_lockstep(6.0,
                                                                                                           sample)
    travelled = plant.plant.joint_sensors()["elbow"] - START["elbow"]
    assert travelled == pytest.approx(0.05 * 3.0, rel=0.05)  # the area under the ramp
    assert max(abs(e) for e in errors) < 0.01  # rad, about 3 cm at 3 m
    assert abs(errors[-1]) < 0.002


def test_stuck_spool_is_a_fault_and_the_valve_goes_fail_safe():
    valve = make_valve()
    valve.attach(private_ports())
    valve.watchdog.active = True
    valve.watchdog.last_valid = 0.0
    valve._avc.values = {"ValveState": 1, "PortFlowCommandExt": 60.0}
    valve._io.rx_time = 0.0
    valve.voltages = (2.5, 0.5)
    valve.position = 0.5
    t = 0.0
    while t < 0.7:  # commands keep arriving, the spool never moves
        valve.watchdog.last_valid = t
        valve.now = t
        valve._io.rx_time = t
        valve.step(t)
        t += 0.01
    assert valve.monitor.faulted and valve.mode == ValveMode.Fault
    assert valve.spool_reference == 0.0
    assert dm1.Dtc(dm1.SPN_SPOOL_MONITOR, Fmi.MechanicalNotResponding, 1) in valve.dtcs()


def test_address_claim_contention_lower_name_wins():
    ports = private_ports()
    winner = ValveNode(CRANE.joint("shoulder"), ValveSettings(1, 0x81, identity=1), CODECS)
    loser = ValveNode(CRANE.joint("elbow"), ValveSettings(1, 0x81, identity=2), CODECS)
    loser.name = "Valve1b"
    listener = Node("ServiceTool", CODECS, 0xF9)
    claims = []
    listener.subscribe("machine", "AddressClaimed", handler=lambda d, now: claims.append((d.source,
                                                                                            d.values["IdentityNumber"])))
    for node in (winner, loser, listener):
        node.attach(ports)
    for k in range(5):
        for node in (loser, winner, listener):
            node.drain("machine")
            node.tick(k * 0.01)
    assert loser.claim.lost and not winner.claim.lost
    assert (0xFE, 2) in claims  # "cannot claim" from the null address
    assert claims.count((0x81, 1)) >= 2  # the winner defended its address
    sent_before = loser.sent["machine"]
    for k in range(5, 30):
        loser.tick(k * 0.01)
    assert loser.sent["machine"] == sent_before  # silent without an address
    assert math.isclose(loser.spool_reference, 0.0)
    rig_before = loser.sent["rig"]
    assert loser.send("rig", "TickAck_Valve1", {"TickNumber": 30, "MachineFrames": 0})   # lockstep goes on
    loser.tick(0.31)
    assert loser.sent["rig"] == rig_before + 2   # and its spool's wire to the plant: the ack and a reference
