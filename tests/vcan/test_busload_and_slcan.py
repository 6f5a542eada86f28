"""Against can-utils in the test VM: `cranehil protocol busload`'s figure for the DBC's cyclic traffic and what
`canbusload` measures of that traffic played onto vcan0 at the bus's bit rate; and a valve on an slcan adapter
(`slcanpty`'s pseudo-terminal, bridged to vcan0) that the controller drives like any other."""

import contextlib
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import can
import cantools
import pytest

from cranehil.dbc import MACHINE_DBC, RIG_DBC
from cranehil.dbc.busload import bus_load
from cranehil.dbc.codec import bus_codecs
from tests.vcan.guest import need
from tests.vcan.vm import IN_GUEST

HAVE_VCAN = Path("/sys/class/net/vcan0").exists() and Path("/sys/class/net/vcan1").exists()
pytestmark = [pytest.mark.vcan,
              pytest.mark.skipif(not HAVE_VCAN and not os.environ.get(IN_GUEST),
                                 reason="no vcan0/vcan1 (make test runs these in a VM)")]
BUSLOAD_MARGIN = 1.5   # percentage points: canbusload's whole-percent figure and its one-second windows
SECONDS = 6


def cyclic_log(dbc: Path, program: str, interface: str, seconds: float, out: Path) -> None:
    """`seconds` of every cyclic message of `dbc` (those of valve program `program` or of any) at its cycle time,
    as a candump log, read with stock cantools (not cranehil's codec)."""
    db = cantools.database.load_file(str(dbc))
    lines = []
    for msg in db.messages:
        tied = msg.dbc.attributes.get("ValveProgram")
        tied = tied.definition.choices[tied.value] if tied is not None else "Any"
        if not msg.cycle_time or tied not in ("Any", program):
            continue
        arb = f"{msg.frame_id:08X}" if msg.is_extended_frame else f"{msg.frame_id:03X}"
        for k in range(int(seconds * 1000 / msg.cycle_time)):
            lines.append((k * msg.cycle_time / 1000, f"{interface} {arb}#{'55' * msg.length}"))
    out.write_text("".join(f"({1000 + t:.6f}) {frame}\n" for t, frame in sorted(lines)))


@pytest.mark.parametrize("bus", ["machine", "rig"])
def test_the_worst_case_busload_agrees_with_canbusload_on_the_same_traffic(bus, tmp_path):
    codec = bus_codecs()[bus]
    program, expected = bus_load(codec).worst
    interface = "vcan0" if bus == "machine" else "vcan1"
    log = tmp_path / "cyclic.log"
    cyclic_log(MACHINE_DBC if bus == "machine" else RIG_DBC, program, interface, SECONDS, log)
    meter = subprocess.Popen([need("canbusload"), f"{interface}@{codec.bitrate}"], stdout=subprocess.PIPE, text=True)
    try:
        time.sleep(1.0)
        subprocess.run([need("canplayer"), "-I", str(log)], check=True, timeout=SECONDS + 60)
        time.sleep(1.5)
    finally:
        meter.terminate()
        out, _ = meter.communicate(10)
    loads = [int(m.group(1)) for m in re.finditer(rf"{interface}@{codec.bitrate}\s+\d+\s+\d+\s+\d+\s+(\d+)%", out)]
    busy = sorted(loads)[-(SECONDS - 2):]   # the seconds wholly inside the playback
    assert len(busy) == SECONDS - 2 and min(busy) > 0, out
    for measured in busy:
        assert abs(measured - 100 * expected) <= BUSLOAD_MARGIN, (measured, 100 * expected, out)


@contextlib.contextmanager
def slcan_adapter(interface: str):
    """can-utils' slcanpty: a pseudo-terminal that speaks the Lawicel/slcan protocol, bridged to `interface`;
    its device path."""
    before = set(os.listdir("/dev/pts"))
    proc = subprocess.Popen([need("slcanpty"), "/dev/ptmx", interface], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 20
        new = set()
        while time.monotonic() < deadline and not new:
            new = set(os.listdir("/dev/pts")) - before - {"ptmx"}
            time.sleep(0.1)
        assert new, f"slcanpty made no pseudo-terminal: {proc.poll()}"
        yield f"/dev/pts/{min(new, key=int)}"
    finally:
        proc.terminate()
        proc.wait(10)


def test_a_run_on_an_slcan_adapter_meets_its_bounds_and_its_frames_cross_the_adapter(tmp_path):
    """The whole rig in one process with its machine bus on `slcan:/dev/pts/N` (no rate given: the DBC's
    250 kbit/s is set) runs a short line, meets its bounds, and every machine frame it recorded went out through
    the adapter onto vcan0, where candump saw it."""
    log = tmp_path / "vcan0.log"
    with slcan_adapter("vcan0") as tty, log.open("w") as f:
        dump = subprocess.Popen([need("candump"), "-L", "vcan0"], stdout=f)
        time.sleep(0.5)
        try:
            run = subprocess.run([sys.executable, "-m", "cranehil", "run", "line", "--set", "path.legs_m=[[0.1, 0.0]]",
                                  "--set", "lead_in_s=0.5", "--set", "settle_s=0.5", "--bus", f"slcan:{tty}",
                                  "--rig-bus", "socketcan:vcan1", "--json", "--out", str(tmp_path / "slcan.mcap")],
                                 capture_output=True, text=True, timeout=600)
            time.sleep(1.0)
        finally:
            dump.terminate()
            dump.wait(10)
    assert run.returncode == 0, run.stderr[-3000:]
    result = json.loads(run.stdout)
    assert all(result["passed"].values()) and result["passed"], result["passed"]
    crossed = [line for line in log.read_text().splitlines() if " vcan0 " in line]
    assert len(crossed) == result["frames"]["machine"] > 500, (len(crossed), result["frames"])


def heard_from(source: int, interface: str, seconds: float) -> None:
    """Wait until a frame from J1939 address `source` arrives on `interface`."""
    bus = can.Bus(interface="socketcan", channel=interface)
    try:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            msg = bus.recv(1.0)
            if msg is not None and msg.is_extended_id and msg.arbitration_id & 0xFF == source:
                return
    finally:
        bus.shutdown()
    pytest.fail(f"nothing from 0x{source:02X} on {interface} within {seconds:g} s")


def test_a_valve_on_an_slcan_adapter_answers_the_service_tool_on_vcan0():
    """Both ways through the adapter: a valve on `slcan:/dev/pts/N@250000` and `cranehil param` on vcan0 read its
    parameters (requests in through slcanpty, answers out through it)."""
    with slcan_adapter("vcan0") as tty:
        valve = subprocess.Popen([sys.executable, "-m", "cranehil", "valve", "--name", "elbow", "--bus",
                                  f"slcan:{tty}@250000", "--rig-bus", "socketcan:vcan1", "--duration", "300",
                                  "--store", "/nonexistent/valve-elbow.json"], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        try:
            heard_from(0x82, "vcan0", 200.0)   # the valve is up (a Python process starts slowly in the guest)
            listed = subprocess.run([sys.executable, "-m", "cranehil", "param", "--bus", "socketcan:vcan0", "--valve",
                                     "elbow", "--timeout", "2", "--json", "list"], capture_output=True, text=True,
                                    timeout=280)
        finally:
            valve.terminate()
            valve.communicate(30)
    assert listed.returncode == 0, listed.stderr[-3000:]
    names = {row["name"] for row in json.loads(listed.stdout)}
    assert {"CommandTimeout", "JointKp"} <= names, names
