"""The loop end to end: operator → controller → valves → plant → sensors, recorded to MCAP."""

import json
import subprocess
import sys
import threading
import time
import uuid

import can
import pytest
from mcap.reader import make_reader

from cranehil.dbc.codec import bus_codecs
from cranehil.rig.recording.log_reader import LogFrames
from cranehil.rig.recording.run_file import settle_recording
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, build_nodes, run_scenario
from cranehil.runtime.busspec import open_bus, parse_bus_spec
from cranehil.runtime.clock import TICK_S
from cranehil.runtime.node import Node
from cranehil.runtime.port import BusPort
from cranehil.runtime.runner import LocalRunner, serve_lockstep
from tests.rig.recording.recorded import decoded, raw_frames

SHORT = ["path.legs_m=[[0.3, 0.0], [0.0, 0.2]]", "path.pause_s=0.5", "settle_s=0.5"]


def read_mcap(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {ch.topic for ch in summary.channels.values()}
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        attachments = {a.name for a in reader.iter_attachments()}
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return topics, counts, attachments, metadata


@pytest.mark.slow
def test_rectangle_cli_json_and_recording(tmp_path):
    out = tmp_path / "rect.mcap"
    proc = subprocess.run([sys.executable, "-m", "cranehil.cli", "run", "rectangle", "--seed", "4", "--json",
                           "--out", str(out)], capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    for key in ("scenario", "seed", "sim_time_s", "wall_time_s", "path_error_rms_m", "path_error_max_m", "mcap"):
        assert key in result
    assert result["scenario"] == "rectangle" and result["seed"] == 4
    assert result["sim_time_s"] == pytest.approx(41.0)
    assert result["path_error_rms_m"] < 0.02 and result["path_error_max_m"] < 0.05
    assert all(result["passed"].values())
    topics, counts, attachments, metadata = read_mcap(result["mcap"])
    assert {"/machine/frames", "/rig/frames", "/machine/signals", "/rig/signals"} <= topics
    assert counts["/machine/frames"] <= 41 * 100 + 1 < result["frames"]["machine"]   # a batch a tick at most
    assert metadata["cranehil.frames"]["/machine/frames"] == str(result["frames"]["machine"])
    assert metadata["cranehil.recording"] == {"format": "2"}
    # every cyclic message at its DBC rate: 50 Hz commands over 41 s
    assert len(decoded(result["mcap"], "/machine/AuxValveCommand_2")) == pytest.approx(41 * 50, abs=3)
    assert {"crane.dbc", "rig.dbc", "hmf680.toml", "scenario-rectangle.toml"} <= attachments
    assert metadata["run"]["seed"] == "4"


def test_tool_centre_moves_along_the_short_path_and_valves_follow(tmp_path):
    scenario = load_scenario("rectangle", SHORT)
    result = run_scenario(scenario, RunOptions(out=tmp_path / "short.mcap"))
    assert result["path_error_max_m"] < scenario.bounds["path_error_max_m"]
    assert result["path_error_rms_m"] < scenario.bounds["path_error_rms_m"]
    tool = [values for _, values in decoded(result["mcap"], "/rig/PlantTool")]
    start, end = tool[0], tool[-1]
    # the path is a +x leg and a +y leg: the tool centre ends 0.3 m out and 0.2 m up
    assert end["ToolX"] - start["ToolX"] == pytest.approx(0.3, abs=0.01)
    assert end["ToolY"] - start["ToolY"] == pytest.approx(0.2, abs=0.01)


def test_same_seed_same_bytes_and_other_seed_differs(tmp_path):
    a, b, c = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "c.mcap"
    run_scenario(load_scenario("rectangle", SHORT), RunOptions(out=a))
    run_scenario(load_scenario("rectangle", SHORT), RunOptions(out=b))
    run_scenario(load_scenario("rectangle", [*SHORT, "seed=2"]), RunOptions(out=c))
    assert a.read_bytes() == b.read_bytes()

    def messages(path):   # the frames, not the metadata (which names the seed)
        with open(path, "rb") as f:
            return [(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages(log_time_order=True)]

    one, other = messages(a), messages(c)
    assert len(one) == len(other) and one != other
    assert sum(x != y for x, y in zip(one, other, strict=True)) > 0.1 * len(one)   # the noise: most sensor frames


def _split_run(scenario, split, foreign: int = 0):
    """The scenario with each node in its own thread on its own python-can connections, as separate processes
    would be, in lockstep; with `foreign`, another ECU floods the machine bus with that many frames meanwhile.
    Returns the ticks each node served and the master's ticks."""
    codecs = bus_codecs()
    tag = uuid.uuid4().hex
    nodes, operator, recorder = build_nodes(scenario, codecs, split)

    def ports():
        return {bus: BusPort(bus, open_bus(parse_bus_spec(f"virtual:{tag}-{bus}"))) for bus in codecs}

    node_ports = [ports() for _ in nodes]
    master_ports = ports()
    served = [0] * len(nodes)

    def serve(i):
        served[i] = serve_lockstep(nodes[i], node_ports[i], TICK_S)

    threads = [threading.Thread(target=serve, args=(i,), daemon=True) for i in range(len(nodes))]
    for t in threads:
        t.start()
    flood = threading.Thread(target=_flood, args=(f"virtual:{tag}-machine", foreign), daemon=True)
    flood.start()
    runner = LocalRunner([], master_ports, TICK_S, clock_node=Node("RigClock", codecs),
                         remote_participants=tuple(n.name for n in nodes))
    stats = runner.run_lockstep(scenario.duration_s, lambda: operator.done)
    for t in [*threads, flood]:
        t.join(30)
    for p in [*node_ports, master_ports]:
        for port in p.values():
            port.close()
    settle_recording(split, recorder, finished=True)
    return served, stats.ticks


def _foreign_ids() -> list[int]:
    """Proprietary-B identifiers from address 0x33 whose PGN is no DBC message: traffic no rig node listens to."""
    machine = bus_codecs()["machine"]
    return [0x18FF0033 | g << 8 for g in range(256) if not machine.is_own(0x18FF0020 | g << 8, True)]


def _flood(bus_name: str, count: int) -> None:
    """`count` frames of `_foreign_ids`, a few at a time."""
    ids = _foreign_ids()
    bus = open_bus(parse_bus_spec(bus_name))
    try:
        for k in range(count):
            bus.send(can.Message(arbitration_id=ids[k % len(ids)], data=bytes([k % 256]) * 8, is_extended_id=True))
            if k % 20 == 0:
                time.sleep(0.002)
    finally:
        bus.shutdown()


def _messages(path, skip=()):
    with open(path, "rb") as f:
        return [(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages(log_time_order=True)
                if ch.topic not in skip]


def test_nodes_on_their_own_bus_connections_record_the_same_bytes(tmp_path):
    local, split = tmp_path / "local.mcap", tmp_path / "split.mcap"
    scenario = load_scenario("rectangle", SHORT)
    run_scenario(scenario, RunOptions(out=local))
    served, ticks = _split_run(scenario, split)
    assert served == [ticks] * len(served)
    assert split.read_bytes() == local.read_bytes()


def test_foreign_traffic_is_recorded_apart_and_moves_no_rig_frame(tmp_path):
    """Another ECU on the machine bus during a lockstep run: its frames are recorded on /machine/foreign, and
    lockstep, counting only the rig's frames, cuts the ticks as without it: the rig's messages are the same."""
    local, split = tmp_path / "local.mcap", tmp_path / "split.mcap"
    scenario = load_scenario("rectangle", SHORT)
    run_scenario(scenario, RunOptions(out=local))
    assert len(_foreign_ids()) > 100
    served, ticks = _split_run(scenario, split, foreign=3000)
    assert served == [ticks] * len(served)
    foreign = raw_frames(split, topics=("/foreign",))
    assert 0 < len(foreign) <= 3000 and {m.channel for m in foreign} == {"machine"}
    assert _messages(split, skip={"/machine/foreign"}) == _messages(local)
    assert LogFrames(split).frame_count == LogFrames(local).frame_count + len(foreign)   # exports see them
