"""A node's faulty transceiver: frames lost, repeated, held back or garbled as the fault says (a garbled command
fails its checksum), a node off the bus or restarting, and the lockstep clock's frames always through."""

import can
import pytest

from cranehil.dbc.codec import bus_codecs
from cranehil.dbc.errors import ProtocolError
from cranehil.rig.faults.frame_gate import FrameGate
from cranehil.rig.faults.spec import Fault

CODECS = bus_codecs()
MACHINE = CODECS["machine"]
ADDRESSES = MACHINE.node_addresses


def command(counter: int = 0) -> can.Message:
    values = {"PortFlowCommand": 30.0, "ValveState": 1, "FailSafeMode": 0, "PortFlowCommandExt": 30.0,
              "Counter": counter}
    return MACHINE.encode_frame("AuxValveCommand_3", values, source=ADDRESSES["Controller"])


def status() -> can.Message:
    spec = MACHINE.message("ControllerStatus")
    return can.Message(arbitration_id=MACHINE.arbitration_id(spec, ADDRESSES["Controller"]), is_extended_id=True,
                       data=bytes(8))


def tick() -> can.Message:
    return can.Message(arbitration_id=CODECS["rig"].message("Tick").frame_id, is_extended_id=False, data=bytes(6))


def lets_in(g: FrameGate, bus: str, msg, now: float) -> bool:
    """Whether the gate lets `msg`, received alone, reach its node."""
    return g.admitted(bus, [msg], now) == [msg]


def gate(kind: str, target: str = "AuxValveCommand_3", at_s: float = 1.0, for_s: float | None = 1.0,
         **params) -> FrameGate:
    defaults = {"frame_drop": {"probability": 1.0}, "frame_duplicate": {"probability": 1.0},
                "frame_corrupt": {"probability": 1.0, "bits": 1.0, "dlc": -1.0}}.get(kind, {})
    return FrameGate([Fault(0, kind, target, at_s, for_s, {**defaults, **params})], CODECS, 1, ADDRESSES)


def test_drop_only_the_targeted_message_only_while_the_fault_lasts():
    g = gate("frame_drop")
    before = command()
    assert g.outgoing("machine", before, 0.5) == [before]
    assert g.outgoing("machine", command(), 1.5) == []
    assert len(g.outgoing("machine", status(), 1.5)) == 1
    assert len(g.outgoing("machine", command(), 2.0)) == 1


def test_drop_with_a_probability_loses_about_that_share():
    g = gate("frame_drop", probability=0.3, for_s=None)
    kept = sum(len(g.outgoing("machine", command(), 1.0 + i * 0.01)) for i in range(2000))
    assert 1300 < kept < 1500   # 70 % of 2000, binomial sigma 20


def test_a_node_target_takes_every_frame_from_its_address():
    g = gate("frame_drop", target="Controller")
    assert g.outgoing("machine", command(), 1.5) == [] and g.outgoing("machine", status(), 1.5) == []
    valve = can.Message(arbitration_id=(command().arbitration_id & ~0xFF) | ADDRESSES["Valve3"], is_extended_id=True,
                        data=bytes(8))
    assert len(g.outgoing("machine", valve, 1.5)) == 1


def test_duplicate_and_delay():
    assert len(gate("frame_duplicate").outgoing("machine", command(), 1.5)) == 2
    g = gate("frame_delay", delay_ms=50.0)
    first = command(1)
    assert g.outgoing("machine", first, 1.5) == [] and g.held(1.54) == []
    (bus, late), = g.held(1.55)
    assert bus == "machine" and late is first and g.held(1.6) == []


def test_a_corrupted_command_differs_in_one_bit_and_fails_its_checksum():
    good = command()
    (bad,) = gate("frame_corrupt").outgoing("machine", good, 1.5)
    flipped = sum(bin(a ^ b).count("1") for a, b in zip(good.data, bad.data, strict=True))
    assert flipped == 1 and len(bad.data) == 8
    MACHINE.decode(good.arbitration_id, bytes(good.data), True)
    with pytest.raises(ProtocolError):
        MACHINE.decode(bad.arbitration_id, bytes(bad.data), True)
    (short,) = gate("frame_corrupt", dlc=4.0).outgoing("machine", good, 1.5)
    assert short.dlc == 4 and bytes(short.data) == bytes(good.data[:4])


def test_bus_off_silences_the_machine_bus_only():
    g = gate("bus_off", target="Controller")
    assert g.outgoing("machine", status(), 1.5) == [] and not lets_in(g, "machine", status(), 1.5)
    assert g.running(1.5) and lets_in(g, "rig", tick(), 1.5)
    assert len(g.outgoing("machine", status(), 2.5)) == 1 and lets_in(g, "machine", status(), 2.5)


def test_a_reset_valve_is_off_while_it_boots_then_restarts_once():
    g = gate("valve_reset", target="extension", at_s=1.0, for_s=0.2, boot_s=0.2)
    assert g.running(0.9) and not g.restart_due(0.9)
    assert not g.running(1.1) and g.outgoing("machine", command(), 1.1) == [] and not lets_in(g, "rig", command(), 1.1)
    clock = tick()
    assert g.outgoing("rig", clock, 1.1) == [clock] and lets_in(g, "rig", clock, 1.1)   # the simulation's
    assert g.running(1.2) and g.restart_due(1.2) and not g.restart_due(1.3)


def test_a_dead_valve_never_restarts():
    g = gate("valve_silent", target="extension", for_s=None)
    assert not g.running(100.0) and not g.restart_due(100.0)
