"""cranehil's nodes among the Linux kernel's own J1939 stack (`can-j1939`) and can-utils' J1939 tools, on vcan0
in the test VM: a kernel J1939 socket reads a valve's DM1 with two DTCs, put back together by the kernel's
transport protocol; it sends the global Request for Address Claimed and every valve answers with a NAME that
decodes by J1939-81's field layout; and `j1939acd`, claiming a valve's address with a NAME that wins, makes the
valve yield (cannot claim, then silence) and the controller report the lost valve."""

import contextlib
import os
import socket
import subprocess
import threading
import time
from pathlib import Path

import can
import pytest

from cranehil.dbc import dm1
from cranehil.dbc.codec import bus_codecs
from cranehil.dbc.vocabulary import Fmi
from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.gateway.controller_node import ControllerNode
from cranehil.model.crane import CRANE_DIR, JOINTS, load_crane
from cranehil.rig.system.buses import bus_ports
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.vcan.guest import need
from tests.vcan.vm import IN_GUEST

HAVE_VCAN = Path("/sys/class/net/vcan0").exists()
pytestmark = [pytest.mark.vcan,
              pytest.mark.skipif(not HAVE_VCAN and not os.environ.get(IN_GUEST),
                                 reason="no vcan0 (make test runs these in a VM)")]

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
CODECS = bus_codecs()
TOOL = 0xF9
PGN_REQUEST, PGN_ADDRESS_CLAIMED, PGN_DM1 = 0xEA00, 0xEE00, 0xFECA
SOL_CAN_J1939 = socket.SOL_CAN_BASE + socket.CAN_J1939   # linux/can/j1939.h; Python names the options, not the level


def j1939_socket(address: int = TOOL) -> socket.socket:
    """A kernel J1939 socket on vcan0 at `address`, hearing every PGN to anyone (promiscuous)."""
    try:
        sock = socket.socket(socket.AF_CAN, socket.SOCK_DGRAM, socket.CAN_J1939)
    except OSError as exc:   # the can-j1939 module is not loaded: in the VM that is the VM's fault, never a skip
        pytest.fail(f"no kernel J1939 socket: {exc}")
    sock.setsockopt(SOL_CAN_J1939, socket.SO_J1939_PROMISC, 1)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    sock.bind(("vcan0", socket.J1939_NO_NAME, socket.J1939_NO_PGN, address))
    sock.settimeout(0.5)
    return sock


def receive(sock: socket.socket, seconds: float, done) -> list[tuple[int, int, bytes]]:
    """(PGN, source address, message) as the kernel hands them up, until `done(list)` or `seconds` pass."""
    got: list[tuple[int, int, bytes]] = []
    end = time.monotonic() + seconds
    while time.monotonic() < end and not done(got):
        with contextlib.suppress(TimeoutError):
            data, (_, _, pgn, source) = sock.recvfrom(1785)
            got.append((pgn, source, data))
    return got


@contextlib.contextmanager
def running(nodes, seconds: float):
    """`nodes` in real time on vcan0/vcan1 in a thread for `seconds`, joined at the end."""
    def run():
        with bus_ports("socketcan:vcan0", "socketcan:vcan1") as ports:
            LocalRunner(nodes, ports, 0.01).run_realtime(seconds)
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        yield
    finally:
        thread.join(seconds + 60)
        assert not thread.is_alive(), "the nodes did not stop"


class Wiring(Node):
    """The plant's side of every valve's connector: spool centred, both analog inputs at mid-range (2.5 V), so
    that the valves are healthy and the controller has no fault of theirs to report."""

    def __init__(self):
        super().__init__("Plant", CODECS)
        for j in JOINTS:
            self.every("rig", f"ValveInputs_{CRANE.joint(j).valve_number}",
                       lambda now: {"SpoolPosition": 0.0, "AnalogInput1": 2.5, "AnalogInput2": 2.5})


def valves(store: Path | None = None) -> list[ValveNode]:
    """The four valves, numbered and addressed by the crane file; the elbow's (valve 2) from `store`."""
    out = []
    for j in JOINTS:
        n = CRANE.joint(j).valve_number
        out.append(ValveNode(CRANE.joint(j), ValveSettings(n, 0x80 + n, store if j == "elbow" else None), CODECS))
    return out


def j1939_73(message: bytes) -> list[tuple[int, int, int]]:
    """(SPN, FMI, occurrences) of a DM1 message, read as J1939-73 lays it out (not by cranehil's code)."""
    return [(b[0] | b[1] << 8 | (b[2] >> 5) << 16, b[2] & 0x1F, b[3] & 0x7F)
            for b in (message[i:i + 4] for i in range(2, len(message) - 3, 4)) if b != b"\xff" * 4]


def test_the_kernels_transport_protocol_reassembles_a_valves_two_dtcs(tmp_path):
    store = tmp_path / "valve-elbow.json"
    store.write_text("{not json")   # an unreadable stored set, and inputs never connected: two DTCs
    sock = j1939_socket()
    try:
        with running(valves(store), 8.0):
            got = receive(sock, 60.0, lambda g: any(p == PGN_DM1 and len(d) > 8 for p, _, d in g))
    finally:
        sock.close()
    (message,) = [d for p, sa, d in got if p == PGN_DM1 and sa == 0x82 and len(d) > 8][:1]
    assert len(message) == 2 + 4 * 2
    assert sorted(j1939_73(message)) == [(dm1.SPN_SENSOR, Fmi.VoltageBelowNormal, 1),
                                         (dm1.SPN_PARAMETERS, Fmi.OutOfCalibration, 1)]
    assert message[0] >> 2 & 0x3 == 1   # the amber warning lamp


def name_fields(name: int) -> dict[str, int]:
    """A NAME's fields by J1939-81's layout (bit 0 first): identity 21, manufacturer 11, ECU instance 3, function
    instance 5, function 8, reserved 1, vehicle system 7, its instance 4, industry group 3, arbitrary address 1."""
    widths = (("identity", 21), ("manufacturer", 11), ("ecu_instance", 3), ("function_instance", 5),
              ("function", 8), ("reserved", 1), ("vehicle_system", 7), ("vehicle_system_instance", 4),
              ("industry_group", 3), ("arbitrary_address_capable", 1))
    out, at = {}, 0
    for field, width in widths:
        out[field] = name >> at & ((1 << width) - 1)
        at += width
    return out


def test_the_global_request_for_address_claimed_gets_every_valves_name():
    sock = j1939_socket()
    nodes = valves()
    try:
        with running(nodes, 8.0):
            receive(sock, 60.0, lambda g: {sa for p, sa, _ in g if p == PGN_ADDRESS_CLAIMED} >= {0x80, 0x83})
            sock.sendto(PGN_ADDRESS_CLAIMED.to_bytes(3, "little"), ("vcan0", socket.J1939_NO_NAME, PGN_REQUEST, 0xFF))
            got = receive(sock, 20.0, lambda g: len({sa for p, sa, _ in g if p == PGN_ADDRESS_CLAIMED}) == 4)
    finally:
        sock.close()
    names = {sa: int.from_bytes(d, "little") for p, sa, d in got if p == PGN_ADDRESS_CLAIMED}
    assert set(names) == {v.claim.address for v in nodes}
    for valve in nodes:
        fields = name_fields(names[valve.claim.address])
        mine = valve.claim.name_fields
        assert (fields["identity"], fields["manufacturer"], fields["function"], fields["function_instance"],
                fields["industry_group"], fields["arbitrary_address_capable"]) == (
            mine["IdentityNumber"], mine["ManufacturerCode"], mine["Function"], mine["FunctionInstance"],
            mine["IndustryGroup"], mine["ArbitraryAddressCapable"])


def test_j1939acd_winning_a_valves_address_silences_it_and_the_controller_reports_the_lost_valve():
    j1939acd = need("j1939acd")
    nodes = valves()
    controller = ControllerNode(CRANE, CODECS)
    elbow = nodes[JOINTS.index("elbow")]
    winner = elbow.claim.name - (1 << 40)   # one function code below the valve's: the lower NAME wins
    wire = can.Bus(interface="socketcan", channel="vcan0")   # every frame on vcan0, in the order it came
    heard: list[can.Message] = []
    listener = can.Notifier(wire, [heard.append])
    acd = None
    try:
        with running([Wiring(), controller, *nodes], 25.0):
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not elbow.claim.claimed:
                time.sleep(0.1)
            time.sleep(5.0)   # past the controller's start-up grace, every valve heard
            before = controller.faults.valve
            acd = subprocess.Popen([j1939acd, "-r", "0x82", "-a", "0x82", f"{winner:016x}", "vcan0"],
                                   stderr=subprocess.DEVNULL)
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline and not controller.faults.valve:
                time.sleep(0.1)
            after = controller.faults.valve
    finally:
        if acd is not None:
            acd.terminate()
        listener.stop()
        wire.shutdown()
    assert elbow.claim.lost and (before, after) == (False, True), (before, after, controller.faults)
    frames = [(m.arbitration_id, bytes(m.data)) for m in heard if m.is_extended_id]
    claims = [(k, f"{arb:08X}", data.hex()) for k, (arb, data) in enumerate(frames)   # for the failure's message
              if arb >> 8 & 0x3FF00 == 0xEE00 and arb & 0xFF in (0x82, 0xFE)]
    theirs = [k for k, (arb, data) in enumerate(frames) if arb & 0x3FFFFFF == 0x18EEFF82 & 0x3FFFFFF
              and int.from_bytes(data, "little") == winner]
    cannot = [k for k, (arb, data) in enumerate(frames) if arb & 0xFFFFFF == 0xEEFFFE
              and int.from_bytes(data, "little") == elbow.claim.name]
    assert theirs and len(cannot) == 1 and cannot[0] > theirs[0], (claims, f"{winner:016X}", f"{elbow.claim.name:016X}")
    status = CODECS["machine"].arbitration_id(CODECS["machine"].message("ValveStatus_2"), 0x82)
    assert any(arb == status for arb, _ in frames[:cannot[0]])
    assert not any(arb == status for arb, _ in frames[cannot[0]:])   # silent once it has yielded
