"""The test VM's real CAN controllers: what qemu's emulated SJA1000 (a Kvaser PCIcan card) gives, and what not.

`python -m tests.vcan.vm` gives the guest can0/can1 on one emulated bus (the machine bus, 250 kbit/s) and
can2/can3 on another (the rig bus, 1 Mbit/s), named by PCI slot (see vm.py). What these tests show it models:
a frame crosses its own emulated bus and no other; the sender gets its frame back once the controller has
transmitted it (IFF_ECHO); the bitrate, sample point and an ERROR-ACTIVE state with error counters are
reported; a full transmit queue gives ENOBUFS; a receiver's 64-byte FIFO can overrun under a burst (frames
lost, counted and reported by an error frame); listen-only, a down interface and one with no bitrate behave
as on a real card; the kernel's J1939 stack and can-utils' slcanpty work over it.

What it does not model, and what no test of the rig may rely on: bus time (a frame arrives as soon as it is
written, at any bitrate, so bus load is not felt); ACK (a controller alone on its bus still "transmits"); bus
errors, error counters other than 0, error-warning, error-passive and bus-off (so restart-ms never acts and a
restart is refused); self-test (`loopback on`) mode, which never completes a transmission.

They run where vm.py's CRANEHIL_CAN_MACHINE/CRANEHIL_CAN_RIG are set (the guest); elsewhere they are skipped.
"""

import contextlib
import errno
import json
import os
import re
import socket
import struct
import subprocess
import time
from pathlib import Path

import can
import pytest

from tests.vcan.guest import need
from tests.vcan.vm import CAN_BUSES, CAN_ENV, CAN_INTERFACES, CAN_RESTART_MS, IN_GUEST

pytestmark = [pytest.mark.vcan,
              pytest.mark.skipif(not os.environ.get(CAN_ENV["machine"]) and not os.environ.get(IN_GUEST),
                                 reason="no emulated CAN controllers (they exist in the test VM: tests/vcan/vm.py)")]

BITRATE = {name: bitrate for bitrate, cards in CAN_BUSES.values() for name, _ in cards}
SLOT = {name: slot for _, cards in CAN_BUSES.values() for name, slot in cards}
TXQUEUELEN = 10   # the kernel's default for a CAN interface
CAN_RAW_ERR_FILTER = 2   # linux/can/raw.h (the socket module lacks it)
CAN_ERR_CRTL, CAN_ERR_CRTL_RX_OVERFLOW = 0x004, 0x01   # linux/can/error.h


def interfaces(bus: str) -> list[str]:
    names = os.environ.get(CAN_ENV[bus], "")
    if not names:
        pytest.fail(f"{CAN_ENV[bus]} is not set in the test VM (tests/vcan/vm.py sets it)")
    return names.split(",")


@pytest.fixture
def machine() -> list[str]:
    """The machine bus's two controllers, [node under test, peer]: can0, can1."""
    need("ip")
    return interfaces("machine")


@pytest.fixture
def rig() -> list[str]:
    need("ip")
    return interfaces("rig")


def ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(["ip", *args], capture_output=True, text=True, check=False, timeout=30)
    if check and proc.returncode != 0:
        raise AssertionError(f"ip {' '.join(args)}: {proc.stderr.strip()}")
    return proc


def details(name: str) -> dict:
    """`ip -details -statistics -json link show`: flags, txqlen, linkinfo.info_data (state, berr_counter (while up),
    bittiming, ctrlmode), linkinfo.info_xstats (restarts, error_passive, bus_off, ...)."""
    return json.loads(ip("-details", "-statistics", "-json", "link", "show", name).stdout)[0]


def stat(name: str, key: str) -> int:
    return int(Path(f"/sys/class/net/{name}/statistics/{key}").read_text())


def restore(name: str) -> None:
    """The interface as vm.py brings it up."""
    ip("link", "set", name, "down")
    ip("link", "set", name, "txqueuelen", str(TXQUEUELEN))
    ip("link", "set", name, "type", "can", "bitrate", str(BITRATE[name]), "restart-ms", str(CAN_RESTART_MS),
       "listen-only", "off", "loopback", "off")
    ip("link", "set", "up", name)


@pytest.fixture
def reconfigure():
    """`reconfigure(name, *ip_can_args, txqueuelen=None)`: down, changed, up; as vm.py had it after the test."""
    touched: list[str] = []

    def change(name: str, *can_args: str, txqueuelen: int | None = None) -> None:
        touched.append(name)
        ip("link", "set", name, "down")
        if can_args:
            ip("link", "set", name, "type", "can", *can_args)
        if txqueuelen is not None:
            ip("link", "set", name, "txqueuelen", str(txqueuelen))
        ip("link", "set", "up", name)

    yield change
    for name in dict.fromkeys(touched):
        restore(name)


@contextlib.contextmanager
def buses(*channels: str, **kwargs):
    opened = [can.Bus(interface="socketcan", channel=ch, **kwargs) for ch in channels]
    try:
        yield opened
    finally:
        for b in opened:
            b.shutdown()


def error_socket(channel: str) -> socket.socket:
    """A raw socket on `channel` that receives error frames only."""
    s = socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, b"")   # no data frames
    s.setsockopt(socket.SOL_CAN_RAW, CAN_RAW_ERR_FILTER, struct.pack("=I", socket.CAN_ERR_MASK))
    s.bind((channel,))
    s.setblocking(False)
    return s


def error_frames(s: socket.socket) -> list[tuple[int, bytes]]:
    frames = []
    with contextlib.suppress(BlockingIOError):
        while True:
            can_id, _dlc, data = struct.unpack("=IB3x8s", s.recv(16))
            frames.append((can_id & socket.CAN_ERR_MASK, data))
    return frames


def test_each_controller_sits_at_its_pci_slot_up_with_the_bitrate_set(machine, rig):
    assert machine == CAN_INTERFACES["machine"] == ["can0", "can1"] and rig == CAN_INTERFACES["rig"]
    for name in (*machine, *rig):
        device = Path(f"/sys/class/net/{name}/device")
        assert device.resolve().name == f"0000:00:{SLOT[name]:02x}.0"
        assert (device / "driver").resolve().name == "kvaser_pci"
        link = details(name)
        info = link["linkinfo"]["info_data"]
        assert link["linkinfo"]["info_kind"] == "can"
        assert {"UP", "LOWER_UP", "ECHO"} <= set(link["flags"]), link["flags"]
        assert info["bittiming"]["bitrate"] == BITRATE[name]
        assert 0.5 < float(info["bittiming"]["sample_point"]) < 1.0   # the kernel's choice: 0.875, 0.750
        assert info["state"] == "ERROR-ACTIVE"
        assert info["restart_ms"] == CAN_RESTART_MS
        assert link["txqlen"] == TXQUEUELEN


def test_a_frame_crosses_its_own_emulated_bus_and_no_other(machine, rig):
    with buses(*machine, *rig) as (m0, m1, r0, r1):
        for sender, peer, others, msg in [
                (m0, m1, (r0, r1), can.Message(arbitration_id=0x123, data=b"\x11\x22\x33\x44", is_extended_id=False)),
                (m1, m0, (r0, r1), can.Message(arbitration_id=0x0CFE6C17, data=bytes(range(8)))),
                (r1, r0, (m0, m1), can.Message(arbitration_id=0x18FF5080, data=b"\xaa")),
                (r0, r1, (m0, m1), can.Message(arbitration_id=0x7FF, data=b"", is_extended_id=False))]:
            sender.send(msg)
            got = peer.recv(2.0)
            assert got is not None, f"{sender.channel_info} -> {peer.channel_info}: nothing arrived"
            assert (got.arbitration_id, got.is_extended_id, bytes(got.data)) == \
                (msg.arbitration_id, msg.is_extended_id, bytes(msg.data))
            assert peer.recv(0.1) is None   # once
            assert sender.recv(0.05) is None   # its own frame only to a socket that asks for it
            for other in others:
                assert other.recv(0.1) is None, f"{msg} reached the other bus"


def test_the_sender_gets_its_frame_back_once_the_controller_sent_it(machine):
    """IFF_ECHO: the driver hands the frame to the other sockets of the sending host on the controller's
    transmit-complete interrupt (not when queued), marked as sent by this host."""
    node, peer = machine
    assert "ECHO" in details(node)["flags"]
    sent_before, bytes_before = stat(node, "tx_packets"), stat(node, "tx_bytes")
    with buses(node, peer) as (listener, far), buses(node, receive_own_messages=True) as (sender,):
        sender.send(can.Message(arbitration_id=0x321, data=b"\x01\x02\x03", is_extended_id=False))
        echoed = sender.recv(2.0)
        heard = listener.recv(2.0)
        assert far.recv(2.0) is not None
    assert echoed is not None and echoed.arbitration_id == 0x321 and not echoed.is_rx   # its own, as sent
    assert heard is not None and heard.arbitration_id == 0x321 and bytes(heard.data) == b"\x01\x02\x03"
    assert stat(node, "tx_packets") == sent_before + 1 and stat(node, "tx_bytes") == bytes_before + 3


def test_a_transmission_that_never_completes_fills_the_queue_enobufs_and_echoes_nothing(machine, reconfigure):
    """In self-test mode (`loopback on`: the driver asks for a self-reception request, which qemu ignores) the
    controller never transmits, like one that keeps retrying for an ACK: the frames wait in the queue until a
    send gets ENOBUFS, nothing reaches the bus and nothing is echoed."""
    node, peer = machine
    reconfigure(node, "loopback", "on", txqueuelen=1)
    sent_before = stat(node, "tx_packets")
    with buses(node, peer) as (listener, far):
        sender = can.Bus(interface="socketcan", channel=node)
        try:
            accepted, refused = 0, None
            for _ in range(10):
                try:
                    sender.send(can.Message(arbitration_id=0x100 + accepted, data=bytes(8)), timeout=0.1)
                    accepted += 1
                except can.CanOperationError as exc:
                    refused = exc
                    break
        finally:
            sender.shutdown()
        assert refused is not None and refused.error_code == errno.ENOBUFS, refused
        assert 1 <= accepted <= 3   # one in the controller, the queue's one (and the qdisc's slack)
        assert listener.recv(0.3) is None and far.recv(0.1) is None
    assert stat(node, "tx_packets") == sent_before


def run_cangen(*args: str) -> subprocess.Popen:
    need("cangen")
    return subprocess.Popen(["cangen", *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def burst(node: str, frames: int, senders: int = 2) -> list[str]:
    """`senders` cangen at once, as fast as they can write: their error output."""
    procs = [run_cangen(node, "-g", "0", "-n", str(frames), "-L", "8") for _ in range(senders)]
    return [p.communicate(timeout=60)[1] for p in procs]


def test_a_burst_against_txqueuelen_1_gets_enobufs(machine, reconfigure):
    """The controller completes a transmission at once but its interrupt comes when the guest takes it: two
    writers (or a fast one) find the queue of 1 full. Up to six bursts; two writers at once got it in each of
    the 5 bursts tried."""
    node, peer = machine
    reconfigure(node, txqueuelen=1)
    for _ in range(6):
        errors = burst(node, 3000)
        if any("No buffer space available" in e for e in errors):
            break
    else:
        pytest.fail(f"no ENOBUFS in six bursts of 2 x 3000 frames at txqueuelen 1: {errors}")
    with buses(node, peer) as (sender, far):
        sender.send(can.Message(arbitration_id=0x55, data=b"\x55"))   # the queue runs again
        assert far.recv(2.0) is not None


def test_a_frame_the_receivers_fifo_cannot_take_is_lost_but_counted_and_reported(machine):
    """qemu puts a frame into the receiver's 64-byte FIFO (4 or 5 frames) the moment it is sent, unpaced by any
    bitrate, so a receiver whose interrupt comes late loses what does not fit. That happens in about half the
    bursts of two writers, depending on the host's load, so this asserts what holds for each burst: no frame
    is lost silently. Every loss is an RX overrun counted on the receiver with its error frame (CRTL,
    RX_OVERFLOW). Up to six bursts, until one has lost frames."""
    node, peer = machine
    errs = error_socket(peer)
    try:
        for _ in range(6):
            sent, got, over = stat(node, "tx_packets"), stat(peer, "rx_packets"), stat(peer, "rx_over_errors")
            burst(node, 2000)
            time.sleep(0.3)
            sent, got = stat(node, "tx_packets") - sent, stat(peer, "rx_packets") - got
            over = stat(peer, "rx_over_errors") - over
            reported = [data for can_id, data in error_frames(errs)
                        if can_id & CAN_ERR_CRTL and data[1] & CAN_ERR_CRTL_RX_OVERFLOW]
            lost = sent - got
            assert (lost > 0) == (over > 0) and lost >= over, f"{sent} sent, {got} received, {over} overruns"
            assert len(reported) == over, f"{over} overruns, {len(reported)} error frames"
            if over:
                break
    finally:
        errs.close()


def test_bus_time_is_not_modelled_a_frame_is_sent_at_once_at_any_bitrate(machine, reconfigure):
    """200 frames of 8 bytes take at least 200 x 111 bits / 10 kbit/s = 2.2 s on a real bus: here a tenth (and
    the peer may lose some of them to an RX overrun: see the test above)."""
    node, peer = machine
    for name in machine:
        reconfigure(name, "bitrate", "10000")
    assert details(node)["linkinfo"]["info_data"]["bittiming"]["bitrate"] == 10000
    sent_before, rx_before = stat(node, "tx_packets"), stat(peer, "rx_packets")
    start = time.monotonic()
    proc = run_cangen(node, "-g", "0", "-n", "200", "-L", "8", "-p", "100")
    assert proc.wait(timeout=60) == 0, proc.stderr.read()
    elapsed = time.monotonic() - start
    assert stat(node, "tx_packets") - sent_before == 200   # each counted when its transmission completed
    assert stat(peer, "rx_packets") > rx_before
    assert elapsed < 1.1, f"200 frames at 10 kbit/s took {elapsed:.2f} s: is bus time modelled now?"


def test_a_controller_alone_on_its_bus_stays_error_active_with_zero_counters(machine):
    """No ACK is modelled: with its peer down the node's frames are 'sent', no error frame comes, the error
    counters stay 0 and the state ERROR-ACTIVE (a real SJA1000 would go error-passive), and a restart is refused
    since the controller is never bus-off."""
    node, peer = machine
    ip("link", "set", peer, "down")
    errs = error_socket(node)
    try:
        sent_before = stat(node, "tx_packets")
        with buses(node) as (sender,):
            for i in range(50):
                sender.send(can.Message(arbitration_id=0x200 + i, data=b"\x00" * 8), timeout=1.0)
        deadline = time.monotonic() + 2.0
        while stat(node, "tx_packets") < sent_before + 50 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)
        frames = error_frames(errs)
        link = details(node)
        restart = ip("link", "set", node, "type", "can", "restart", check=False)
    finally:
        errs.close()
        ip("link", "set", "up", peer)
    info, xstats = link["linkinfo"]["info_data"], link["linkinfo"]["info_xstats"]
    assert stat(node, "tx_packets") == sent_before + 50
    assert frames == []
    assert info["state"] == "ERROR-ACTIVE"
    assert info["berr_counter"] == {"tx": 0, "rx": 0}
    assert xstats["error_passive"] == 0 and xstats["bus_off"] == 0 and xstats["restarts"] == 0, xstats
    assert restart.returncode != 0 and "Invalid argument" in restart.stderr


def test_a_listen_only_controller_hears_the_bus_and_drops_what_it_is_given(machine, reconfigure):
    node, peer = machine
    reconfigure(peer, "listen-only", "on")
    assert "LISTEN-ONLY" in details(peer)["linkinfo"]["info_data"]["ctrlmode"]
    dropped_before = stat(peer, "tx_dropped")
    with buses(node, peer) as (n, p):
        n.send(can.Message(arbitration_id=0x31, data=b"\x31"))
        heard = p.recv(2.0)
        p.send(can.Message(arbitration_id=0x32, data=b"\x32"))   # accepted by the socket, dropped by the driver
        assert n.recv(0.5) is None
    assert heard is not None and heard.arbitration_id == 0x31
    assert stat(peer, "tx_dropped") == dropped_before + 1


def test_python_can_opens_a_down_interface_and_its_send_fails_network_is_down(rig):
    _, peer = rig
    ip("link", "set", peer, "down")
    try:
        with buses(peer) as (b,), pytest.raises(can.CanOperationError) as exc:
            b.send(can.Message(arbitration_id=1, data=b"x"))
    finally:
        ip("link", "set", "up", peer)
    assert exc.value.error_code == errno.ENETDOWN


def test_a_controller_without_a_bitrate_cannot_be_brought_up(rig):
    """The card unbound and bound again: a fresh interface with no bit timing, as a real card has at boot."""
    node, peer = rig
    pci = f"0000:00:{SLOT[peer]:02x}.0"
    driver = Path("/sys/bus/pci/drivers/kvaser_pci")
    (driver / "unbind").write_text(pci)
    (driver / "bind").write_text(pci)
    try:
        fresh = next(Path(f"/sys/bus/pci/devices/{pci}/net").iterdir()).name
        info = details(fresh)["linkinfo"]["info_data"]
        up = ip("link", "set", "up", fresh, check=False)
        with buses(fresh) as (b,), pytest.raises(can.CanOperationError) as exc:
            b.send(can.Message(arbitration_id=1, data=b"x"))
    finally:
        fresh = next(Path(f"/sys/bus/pci/devices/{pci}/net").iterdir()).name
        if fresh != peer:
            ip("link", "set", "dev", fresh, "name", peer)
        restore(peer)
    assert "bittiming" not in info and info["state"] == "STOPPED", info
    assert up.returncode != 0 and "Invalid argument" in up.stderr
    assert exc.value.error_code == errno.ENETDOWN
    with buses(node, peer) as (n, p):   # the card works again
        n.send(can.Message(arbitration_id=0x44, data=b"\x44"))
        assert p.recv(2.0) is not None


class Background:
    """A tool run line-buffered into a file (can-utils' tools do not flush a pipe), killed at the end."""

    def __init__(self, tmp_path: Path, *cmd: str):
        need(cmd[0])
        need("stdbuf")
        self.out = tmp_path / f"{cmd[0]}.out"
        with self.out.open("w") as f:
            self.proc = subprocess.Popen(["stdbuf", "-oL", *cmd], stdout=f, stderr=subprocess.STDOUT)

    def wait_for(self, pattern: str, timeout_s: float = 10.0) -> re.Match:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if m := re.search(pattern, self.out.read_text(), re.MULTILINE):
                return m
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f"no {pattern!r} from {self.proc.args}: {self.out.read_text()!r}")

    def stop(self) -> None:
        stop(self.proc)


def stop(proc: subprocess.Popen) -> None:
    """Kill `proc`; one that a kernel call holds past 5 s is an error of its test, not a hung suite."""
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=5)


def test_the_kernels_j1939_stack_carries_a_transport_protocol_transfer(machine, tmp_path):
    """testj1939: 20 bytes from 0x80 on can0 to 0x90 on can1, PGN 0x12300, by TP (RTS, CTS, 3 packets, ACK). The
    three packets come back to back, and can1's 64-byte FIFO loses what its late interrupt does not take in time
    (the test above): a transfer that failed with an RX overrun counted on either side is tried once more; one
    that failed without is this test's failure."""
    need("testj1939")
    node, peer = machine
    for attempt in range(2):
        overruns = [stat(name, "rx_over_errors") for name in (node, peer)]
        receiver = Background(tmp_path, "testj1939", "-v", "-r", f"{peer}:0x90")
        try:
            receiver.wait_for(r"^- recvfrom\(")   # printed after bind: can1's J1939 stack answers the RTS
            sender = subprocess.Popen(["testj1939", "-s20", f"{node}:0x80", ":0x90,0x12300"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            try:
                sent = sender.wait(timeout=20) == 0
            except subprocess.TimeoutExpired:
                sent = False
            finally:
                stop(sender)
            if sent:
                receiver.wait_for(r"^00010 ")   # the last line: bytes 0x10..0x13
        finally:
            receiver.stop()
        overrun = [stat(name, "rx_over_errors") for name in (node, peer)] != overruns
        if sent or not overrun or attempt:
            break
    assert sent, f"no transfer (RX overrun: {overrun}): {sender.stderr.read()!r}; {receiver.out.read_text()!r}"
    lines = [line for line in receiver.out.read_text().splitlines() if not line.startswith("- ")]   # -v's calls
    # "80 12300: 01 23 ...", then "00008     01 23 ..."
    assert lines[0].startswith("80 12300: ")
    data = [int(b, 16) for i, line in enumerate(lines) for b in line.split()[2 if i == 0 else 1:]]
    assert len(data) == 20 and data[:8] == [0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF]


def test_j1939acd_claims_an_address_on_the_emulated_bus(machine):
    need("j1939acd")
    node, peer = machine
    with buses(peer, can_filters=[{"can_id": 0x00EE0000, "can_mask": 0x00FF0000, "extended": True}]) as (p,):
        proc = subprocess.Popen(["j1939acd", "-r", "80", "1122334455667788", node], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            claim = p.recv(5.0)
        finally:
            stop(proc)
    assert claim is not None, "no address claim on the bus"
    assert claim.arbitration_id == 0x18EEFF50   # PGN 0xEE00 to all from the claimed 0x50
    assert bytes(claim.data) == bytes.fromhex("8877665544332211")   # the NAME, little-endian


def test_slcanpty_bridges_python_cans_slcan_interface_to_a_controller(machine, tmp_path):
    """The project's serial-adapter path (`slcan:`) against a real SocketCAN bus: slcanpty speaks the slcan
    protocol on a pty and relays to can0, whose peer can1 sees the frames (and answers)."""
    node, peer = machine
    bridge = Background(tmp_path, "slcanpty", "/dev/ptmx", node)
    try:
        pts = bridge.wait_for(r"slave pseudo-terminal is (\S+)").group(1)
        serial = can.Bus(interface="slcan", channel=pts, bitrate=BITRATE[node], sleep_after_open=0)
        try:
            with buses(peer) as (p,):
                serial.send(can.Message(arbitration_id=0x18FEF100, data=b"\x01\x02"))
                got = p.recv(3.0)
                p.send(can.Message(arbitration_id=0x7FF, data=b"\xca\xfe", is_extended_id=False))
                back = serial.recv(3.0)
        finally:
            serial.shutdown()
    finally:
        bridge.stop()
    assert got is not None and (got.arbitration_id, got.is_extended_id, bytes(got.data)) == \
        (0x18FEF100, True, b"\x01\x02")
    assert back is not None and (back.arbitration_id, back.is_extended_id, bytes(back.data)) == \
        (0x7FF, False, b"\xca\xfe")
