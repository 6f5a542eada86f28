"""SocketCAN for real: python-can on vcan0, the rig split over processes on vcan0/vcan1, can-utils.

These run where the kernel has vcan0 (a CI runner after `modprobe vcan`, or the
guest that `python -m tests.vcan.vm` boots); elsewhere they are skipped, and
`make test` runs them in the guest.
"""

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest
from mcap.reader import make_reader

from cranehil.dbc import MACHINE_DBC
from cranehil.rig.operator.bundled import SUITE_DIR
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from tests.rig.recording.recorded import decoded, first_difference
from tests.vcan.guest import need
from tests.vcan.vm import CAN_INTERFACES, IN_GUEST

HAVE_VCAN = Path("/sys/class/net/vcan0").exists() and Path("/sys/class/net/vcan1").exists()
pytestmark = [pytest.mark.vcan,
              pytest.mark.skipif(not HAVE_VCAN and not os.environ.get(IN_GUEST),
                                 reason="no vcan0/vcan1 (make test runs these in a VM)")]


SHORT = ["path.legs_m=[[0.1, 0.0]]", "path.pause_s=0", "lead_in_s=0.5", "settle_s=0.3"]


def test_python_can_socketcan_round_trip():
    a = can.Bus(interface="socketcan", channel="vcan0")
    b = can.Bus(interface="socketcan", channel="vcan0")
    try:
        sent = [can.Message(arbitration_id=0x18FF8100 + i, data=bytes([i] * 8), is_extended_id=True) for i in range(50)]
        for msg in sent:
            a.send(msg)
        got = [b.recv(2.0) for _ in sent]
        assert [(m.arbitration_id, bytes(m.data)) for m in got] == [(m.arbitration_id, bytes(m.data)) for m in sent]
        assert b.recv(0.05) is None
    finally:
        a.shutdown()
        b.shutdown()


# the buses a rig runs on: the virtual ones, and the guest's emulated SJA1000 controllers (tests/vcan/vm.py)
BUS_PAIRS = {"vcan": ("vcan0", "vcan1"), "sja1000": (CAN_INTERFACES["machine"][0], CAN_INTERFACES["rig"][0])}


def on(pair: str) -> tuple[str, str]:
    """The machine and rig interfaces of `pair`; the emulated controllers exist only in the test VM (a host with
    vcan0 skips them, the guest must have them)."""
    machine, rig = BUS_PAIRS[pair]
    if not Path(f"/sys/class/net/{machine}").exists():
        if os.environ.get(IN_GUEST):
            pytest.fail(f"no {machine} in the test VM: tests/vcan/vm.py brings the emulated controllers up")
        pytest.skip(f"no {machine} (the test VM has the emulated controllers)")
    return machine, rig


def cranehil_up(*args: str, buses: tuple[str, str] = BUS_PAIRS["vcan"]) -> list[str]:
    return [sys.executable, "-m", "cranehil", "up", *args, "--bus", f"socketcan:{buses[0]}", "--rig-bus",
            f"socketcan:{buses[1]}", "--ready-timeout", "900", "--tick-timeout", "120"]


def kill_session(pid: int) -> None:
    """Kill what is left of the session `pid` leads (a node process `up` left behind, or all of it)."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pid, signal.SIGKILL)


def run_up(*args: str, timeout_s: float = 840, buses: tuple[str, str] = BUS_PAIRS["vcan"]
           ) -> subprocess.CompletedProcess:
    """`cranehil up` in a session of its own, killed whole at the end (or past `timeout_s`, within the guest's
    15 minutes a test: then with its error output), so no node process is left to load the guest for the
    tests after."""
    proc = subprocess.Popen(cranehil_up(*args, buses=buses), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        kill_session(proc.pid)
        pytest.fail(f"cranehil up did not finish within {timeout_s:g} s: {proc.communicate()[1][-3000:]}")
    finally:
        kill_session(proc.pid)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.slow
def test_up_one_process_per_node_records_the_same_bytes_as_one_process(tmp_path):
    """On the emulated SJA1000 controllers (the fault's test below does it on vcan0/vcan1, and the outside
    controller's tests run `up` there too: each of the guest's 2-3 minutes a run is spent once per pair)."""
    buses = on("sja1000")
    local = tmp_path / "local.mcap"
    run_scenario(load_scenario("rectangle", SHORT), RunOptions(out=local))
    split = tmp_path / "split.mcap"
    sets = [a for o in SHORT for a in ("--set", o)]
    proc = run_up("rectangle", *sets, "--out", str(split), "--json", buses=buses)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.splitlines()[-1])
    print(f"cranehil up on {'/'.join(buses)}: {result['sim_time_s']:.2f} s simulated in {result['wall_time_s']:.2f} s "
          f"({result['sim_time_s'] / result['wall_time_s']:.2f}x real time, {result['processes']} processes)")
    assert result["processes"] == 8 and all(result["passed"].values()), result
    assert first_difference(split, local) is None


@pytest.mark.slow
def test_a_bus_fault_acts_alike_with_one_process_per_node(tmp_path):
    """The fault suite's lost commands (the extension valve's, for 0.5 s) with one process per node, on
    vcan0/vcan1 (the test above runs `up` on the emulated controllers): the recording is the one-process run's
    byte for byte (the controller's transceiver loses the same frames and lockstep counts only those sent), its
    [[expect]] verdicts (judged from the recording) are the one-process run's, and the valve went to
    fail-safe."""
    buses = on("vcan")
    sets = [*SHORT, 'faults=[{kind="frame_drop", target="AuxValveCommand_3", at_s=1.0, for_s=0.5}]']
    scenario = str(SUITE_DIR / "command-drop.toml")
    local = tmp_path / "local.mcap"
    ran = run_scenario(load_scenario(scenario, sets), RunOptions(out=local))
    split = tmp_path / "split.mcap"
    proc = run_up(scenario, *[a for o in sets for a in ("--set", o)], "--out", str(split), "--json", buses=buses)
    assert proc.returncode in (0, 1), proc.stderr
    assert first_difference(split, local) is None
    result = json.loads(proc.stdout.splitlines()[-1])
    assert result["passed"] == ran["passed"] and len(result["passed"]) == 6
    measured = [math.nan if v["measured"] is None else v["measured"] for v in result["expectations"]]  # JSON null
    assert measured == pytest.approx([v["measured"] for v in ran["expectations"]], nan_ok=True)
    assert proc.returncode == (0 if all(ran["passed"].values()) else 1)
    modes = [(t / 1e9, values["Mode"]) for t, values in decoded(split, "/machine/ValveStatus_3")]
    assert any(mode == 2 and 1.1 <= t <= 1.6 for t, mode in modes)   # ValveMode.FailSafe during the loss


@pytest.mark.slow
def test_up_names_a_killed_node_and_still_finishes_the_recording(tmp_path):
    out = tmp_path / "killed.mcap"
    up = subprocess.Popen(cranehil_up("rectangle", "--out", str(out)), stderr=subprocess.PIPE,
                          stdout=subprocess.PIPE, text=True, start_new_session=True)
    pid = None
    lines = []
    try:
        for line in up.stderr:
            lines.append(line)
            if line.startswith("started Valve2 (pid "):
                pid = int(line.split("pid ")[1].rstrip(")\n"))
                break
        assert pid is not None, "".join(lines)
        time.sleep(20.0)  # let it run a little (in the TCG guest ~1 simulated second)
        os.kill(pid, signal.SIGKILL)
        rest = up.communicate(timeout=600)[1]
    finally:
        kill_session(up.pid)   # with any node process left
    assert up.returncode == 3, rest
    assert "node Valve2 died (killed by signal 9)" in rest
    part = tmp_path / "killed.partial.mcap"   # the run did not finish: its recording stays beside the output
    assert str(part) in rest and not out.exists()
    with open(part, "rb") as f:   # the recorder got SIGTERM and finished the file
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count > 100


def test_candump_log_decodes_with_our_dbc(tmp_path):
    need("candump")
    log = tmp_path / "candump.log"
    with open(log, "w") as f:
        dump = subprocess.Popen(["candump", "-L", "vcan0"], stdout=f)
        time.sleep(0.3)
        try:
            run_scenario(load_scenario("rectangle", SHORT),
                         RunOptions("socketcan:vcan0", "socketcan:vcan1", tmp_path / "r.mcap"))
            time.sleep(0.3)
        finally:
            dump.terminate()
            dump.wait(10)
    lines = log.read_text().splitlines()
    assert len(lines) > 500
    proc = subprocess.run([sys.executable, "-m", "cantools", "decode", "--single-line", str(MACHINE_DBC)],
                          input="\n".join(lines), capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    decoded = [ln for ln in proc.stdout.splitlines() if "::" in ln]
    assert any("ShoulderAngle(" in ln for ln in decoded) and any("AuxValveCommand_2(" in ln for ln in decoded)
    assert len(decoded) > 0.9 * len(lines)  # all but the frames from other senders' addresses (cantools #736)


def test_a_valve_survives_cangen_traffic_and_still_obeys_commands():
    need("cangen")
    from cranehil.dbc.codec import bus_codecs
    from cranehil.dbc.vocabulary import ValveMode
    from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
    from cranehil.model.crane import CRANE_DIR, load_crane

    codecs = bus_codecs()
    valve = ValveNode(load_crane(CRANE_DIR / "hmf680.toml").joint("shoulder"), ValveSettings(1, 0x81), codecs)
    bus = can.Bus(interface="socketcan", channel="vcan0")
    gen = subprocess.Popen(["cangen", "vcan0", "-g", "1", "-I", "r", "-L", "r", "-D", "r", "-e", "-n", "3000"])
    handled, t = 0, 0.0
    try:
        deadline = time.monotonic() + 60
        while gen.poll() is None and time.monotonic() < deadline:
            msg = bus.recv(0.05)
            if msg is not None:
                valve.handle_frame("machine", msg)
                handled += 1
    finally:
        gen.kill()
        gen.wait()
        bus.shutdown()
    # a slow receiver may lose part of a burst to its socket buffer, as real nodes can; what it gets it survives
    assert handled > 300
    codec = codecs["machine"]
    spec = codec.message("AuxValveCommand_1")
    from cranehil.runtime.busspec import open_bus, parse_bus_spec
    from cranehil.runtime.port import BusPort

    valve.attach({"machine": BusPort("machine", open_bus(parse_bus_spec("virtual:cangen-m"))),
                  "rig": BusPort("rig", open_bus(parse_bus_spec("virtual:cangen-r")))})
    try:
        for k in range(4):
            data = codec.encode(spec.name, {"PortFlowCommand": 40, "ValveState": 1, "FailSafeMode": 0,
                                            "PortFlowCommandExt": 40, "Counter": k})
            valve.handle_frame("machine", can.Message(arbitration_id=codec.arbitration_id(spec, 0x20), data=data,
                                                      is_extended_id=True))
            t += 0.01
            valve.tick(t)
    finally:
        for port in valve.ports.values():
            port.close()
    assert valve.mode == ValveMode.Operational and valve.spool_reference > 0.15


def test_a_valve_on_vcan0_takes_commands_only_from_its_controller():
    """On a shared SocketCAN bus a second node at 0x99 sends the valve's command with its own valid counter and
    checksum (full flow), interleaved with the controller's (20 %): the valve follows the controller only."""
    from cranehil.dbc.codec import bus_codecs
    from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
    from cranehil.model.crane import CRANE_DIR, load_crane

    codec = bus_codecs()["machine"]
    spec = codec.message("AuxValveCommand_1")
    from cranehil.runtime.busspec import open_bus, parse_bus_spec
    from cranehil.runtime.port import BusPort

    valve = ValveNode(load_crane(CRANE_DIR / "hmf680.toml").joint("shoulder"), ValveSettings(1, 0x81),
                      bus_codecs())
    valve.attach({bus: BusPort(bus, open_bus(parse_bus_spec(f"virtual:stranger-{bus}"))) for bus in ("machine", "rig")})
    tx, rx = can.Bus(interface="socketcan", channel="vcan0"), can.Bus(interface="socketcan", channel="vcan0")
    refs = []
    try:
        for k in range(20):
            for source, pct in ((0x20, 20), (0x99, 100)):
                data = codec.encode(spec.name, {"PortFlowCommand": pct, "ValveState": 1, "FailSafeMode": 0,
                                                "PortFlowCommandExt": pct, "Counter": k % 16})
                tx.send(can.Message(arbitration_id=codec.arbitration_id(spec, source), data=data,
                                    is_extended_id=True))
                msg = rx.recv(2.0)
                assert msg is not None and msg.arbitration_id & 0xFF == source
                valve.now = 0.01 * k
                valve.handle_frame("machine", msg)
            valve.step(0.01 * k)
            refs.append(valve.spool_reference)
    finally:
        for bus in (tx, rx, *(port.bus for port in valve.ports.values())):
            bus.shutdown()
    assert valve.subscription("machine", "AuxValveCommand_1").foreign == 20 and not valve.sequence_fault
    assert min(refs[2:]) > 0.05 and max(refs) < 0.5
