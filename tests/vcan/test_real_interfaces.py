"""The rig on the test VM's emulated SJA1000 controllers (kvaser_pci, tests/vcan/vm.py), as on a real can0: an
interface that is down or at another bit rate is refused before the run (exit 2, with the command that fixes it);
frames cross the emulated bus from one controller to the other and `cranehil monitor` on the second sees the
first's valve; a transmit queue that never drains overflows (ENOBUFS) and the valve keeps its cycle, counts what it
could not send, names it in DM1 (SPN 639) and the recording marks it."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from cranehil.dbc import dm1
from cranehil.dbc.vocabulary import Fmi
from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.rig.recording.recorder import RecorderNode
from cranehil.rig.system.buses import bus_ports
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS
from tests.vcan.vm import CAN_INTERFACES, IN_GUEST

MACHINE, PEER = CAN_INTERFACES["machine"]
RIG = CAN_INTERFACES["rig"][0]
pytestmark = [pytest.mark.vcan,
              pytest.mark.skipif(not Path(f"/sys/class/net/{MACHINE}").exists() and not os.environ.get(IN_GUEST),
                                 reason="no emulated CAN controllers (make test runs these in a VM)")]
CRANE = load_crane(CRANE_DIR / "hmf680.toml")


def ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True)


def cranehil(*args: str, timeout_s: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cranehil", *args], capture_output=True, text=True,
                          timeout=timeout_s, check=False)


def test_an_interface_that_is_down_or_at_another_bit_rate_is_refused_before_the_run(tmp_path):
    out = tmp_path / "r.mcap"
    ip("link", "set", PEER, "down")
    try:
        down = cranehil("run", "rectangle", "--bus", f"socketcan:{PEER}", "--rig-bus", f"socketcan:{RIG}",
                        "--out", str(out))
        ip("link", "set", PEER, "type", "can", "bitrate", "500000")
        ip("link", "set", PEER, "up")
        fast = cranehil("run", "rectangle", "--bus", f"socketcan:{PEER}", "--rig-bus", f"socketcan:{RIG}",
                        "--out", str(out))
    finally:
        ip("link", "set", PEER, "down")
        ip("link", "set", PEER, "type", "can", "bitrate", "250000", "restart-ms", "100")
        ip("link", "set", PEER, "up")
    assert down.returncode == 2 and f"socketcan:{PEER}: the interface is down" in down.stderr, down.stderr
    assert "bitrate 250000" in down.stderr   # the command that brings it up at the DBC's rate
    assert fast.returncode == 2 and "runs at 500000 bit/s, the bus's DBC says 250000" in fast.stderr, fast.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def test_frames_cross_the_emulated_bus_and_the_monitor_on_the_other_controller_sees_the_valve():
    valve = subprocess.Popen([sys.executable, "-m", "cranehil", "valve", "--name", "elbow", "--bus",
                              f"socketcan:{MACHINE}", "--rig-bus", f"socketcan:{RIG}", "--duration", "120",
                              "--store", "/nonexistent/valve-elbow.json"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        seen = cranehil("monitor", "--bus", f"socketcan:{PEER}", "--duration", "60", timeout_s=300)
    finally:
        valve.terminate()
        valve.communicate(30)
    assert seen.returncode == 0, seen.stderr
    assert "[Valve2]" in seen.stdout and "ValveStatus_2" in seen.stdout, seen.stdout
    assert "Valve2: DM1 SPN 520195 FMI 4" in seen.stdout   # its inputs never connected, across the bus


def test_a_full_transmit_queue_is_counted_reported_and_marked_never_raised(tmp_path):
    """The valve's machine-bus controller never completes a transmission (self-test mode, `loopback on`, which
    qemu's SJA1000 never ends: as a controller alone on its bus keeps retrying for an ACK), with a queue of one
    frame: its first frames wait in the queue, every later one is refused (ENOBUFS). The valve keeps its cycle
    (its rig-bus frames go on), counts what it could not send, names it in DM1 while it lasts and the
    recording marks it. (A flood by cangen on the same queue refused some frames in one run and none in
    the next: qemu completes a transmission the moment the guest takes its interrupt.)"""
    ip("link", "set", MACHINE, "down")
    ip("link", "set", MACHINE, "type", "can", "loopback", "on")
    ip("link", "set", MACHINE, "txqueuelen", "1")
    ip("link", "set", MACHINE, "up")
    valve = ValveNode(CRANE.joint("elbow"), ValveSettings(2, 0x82), CODECS)
    out = tmp_path / "queue.mcap"
    recorder = RecorderNode(CODECS, out, attachments=[], metadata={}, background=False, sim_time=False)
    reported = []

    def watch() -> bool:   # every cycle: does its DM1 name the frames it could not send?
        reported.append(any(d.spn == dm1.SPN_NETWORK and d.fmi == Fmi.AbnormalUpdateRate for d in valve.dtcs()))
        return False

    try:
        with bus_ports(f"socketcan:{MACHINE}", f"socketcan:{RIG}") as ports:
            LocalRunner([valve, recorder], ports, 0.01).run_realtime(10.0, watch)
    finally:
        ip("link", "set", MACHINE, "down")
        ip("link", "set", MACHINE, "type", "can", "loopback", "off")
        ip("link", "set", MACHINE, "txqueuelen", "10")
        ip("link", "set", MACHINE, "up")
        for node in (valve, recorder):
            node.close()
    refused = valve.tx_failed["machine"]
    # the queue's frame and the one in the controller went; the rest were refused, the rig bus's all sent
    assert 1 <= valve.sent["machine"] <= 3 and refused > 50 and valve.sent["rig"] > refused, (refused, valve.sent)
    assert reported[-1] and sum(reported) > len(reported) // 2   # named while it lasts
    with out.open("rb") as f:
        logs = [json.loads(m.data)["message"] for _, c, m in make_reader(f).iter_messages() if c.topic == "/log"]
    noted = [line for line in logs if "refused by the interface" in line]
    assert noted and sum(int(line.split(": ")[1].split()[0]) for line in noted) == refused
