"""`cranehil param` against a valve running in real time on the same (embedded virtual) bus: reads, writes with
the unlock, commit and export/import, results in request order, exit 1 for a refused request and 2 for an unknown
name before anything is sent."""

import json
import threading
import uuid

import pytest

from cranehil.cli import main
from cranehil.dbc.codec import bus_codecs
from cranehil.firmware_sim.param_store import ParamStore
from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.model.crane import load_crane
from cranehil.rig.system.buses import bus_ports
from cranehil.runtime.runner import LocalRunner

CRANE = load_crane("hmf680")


@pytest.fixture
def valve(tmp_path):
    """The shoulder valve (number 1) serving on virtual:<tag>-machine for as long as the test runs."""
    tag = uuid.uuid4().hex
    node = ValveNode(CRANE.joint("shoulder"), ValveSettings(1, 0x81, tmp_path / "shoulder.json"), bus_codecs())
    stop = threading.Event()
    ready = threading.Event()

    def serve():
        with bus_ports(f"virtual:{tag}-machine", f"virtual:{tag}-rig") as ports:
            ready.set()
            LocalRunner([node], ports, node.period_s).run_realtime(120.0, stop.is_set)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    assert ready.wait(10)
    yield node, f"virtual:{tag}-machine", tmp_path / "shoulder.json"
    stop.set()
    thread.join(10)


def param(bus, *args):
    return main(["param", "--bus", bus, "--valve", "shoulder", *args])


def test_get_set_commit_and_the_set_survives_in_the_store(valve, capsys):
    node, bus, store = valve
    assert param(bus, "get", "JointKp", "CommandTimeout") == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[:3] for line in lines] == [["get", "JointKp", "Ok"], ["get", "CommandTimeout", "Ok"]]
    assert float(lines[1].split()[3]) == pytest.approx(0.1)
    assert param(bus, "set", "JointKp=2.5", "CommandTimeout=0.2") == 0
    assert node.params.values["JointKp"] == pytest.approx(2.5) and not node.service.access.unlocked   # locked after
    assert param(bus, "commit") == 0
    values, version = ParamStore(store).load()
    assert values["JointKp"] == pytest.approx(2.5) and version == 1


def test_a_refused_value_is_reported_in_its_turn_and_exits_1(valve, capsys):
    node, bus, _ = valve
    assert param(bus, "--json", "set", "JointKp=1.5", "CommandTimeout=99", "JointKi=0.3") == 1
    results = json.loads(capsys.readouterr().out)
    assert [(r["op"], r["name"], r["status"]) for r in results] == [
        ("unlock", None, "Granted"), ("set", "JointKp", "Ok"), ("set", "CommandTimeout", "OutOfRange"),
        ("set", "JointKi", "Ok"), ("lock", None, "Locked")]
    assert node.params.values["JointKi"] == pytest.approx(0.3)


def test_export_then_import_brings_a_set_back(valve, tmp_path, capsys):
    node, bus, store = valve
    saved = tmp_path / "saved.json"
    assert param(bus, "export", str(saved)) == 0
    exported = json.loads(saved.read_text())["parameters"]
    assert exported["JointKp"] == pytest.approx(node.params.values["JointKp"]) and len(exported) > 10
    assert param(bus, "set", "JointKp=3.5") == 0 and node.params.values["JointKp"] == pytest.approx(3.5)
    assert param(bus, "import", str(saved)) == 0
    assert node.params.values["JointKp"] == pytest.approx(exported["JointKp"])
    assert ParamStore(store).load()[0]["JointKp"] == pytest.approx(exported["JointKp"])   # committed


@pytest.mark.parametrize(("args", "named"), [
    (["get", "JointKq"], "has no parameter 'JointKq'"),
    (["set", "JointKp"], "must look like NAME=VALUE"),
    (["set", "JointKp=fast"], "must look like NAME=VALUE"),
    (["get"], "name at least one parameter"),
    (["commit", "now"], "commit takes no arguments"),
    (["import", "/nonexistent/file.json"], "not a parameter export"),
    (["--timeout", "-1", "list"], "--timeout -1: must be above 0 s"),
    (["--valve", "wrist", "list"], "invalid choice: 'wrist'"),
])
def test_bad_input_is_exit_2_before_anything_is_sent(args, named, capsys):
    code = None
    try:
        code = main(["param", "--bus", "virtual:nobody-listens", "--valve", "shoulder", *args])
    except SystemExit as exc:   # argparse's own refusals
        code = exc.code
    assert code == 2 and named in capsys.readouterr().err


def test_a_refused_write_commits_nothing_and_an_unanswered_export_replaces_nothing(valve, tmp_path, capsys):
    _, bus, store = valve
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"valve": 1, "parameters": {"JointKp": 2.0, "CommandTimeout": 99.0}}))
    assert param(bus, "import", str(bad)) == 1
    assert "nothing committed" in capsys.readouterr().err and ParamStore(store).load() is None
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"valve": 2, "parameters": {"JointKp": 2.0}}))
    assert param(bus, "import", str(other)) == 2 and "not valve 1" in capsys.readouterr().err
    good = tmp_path / "good.json"
    good.write_text("the last good export")
    assert main(["param", "--bus", "virtual:nobody-listens", "--valve", "shoulder", "--timeout", "0.05",
                 "export", str(good)]) == 1
    assert good.read_text() == "the last good export" and not (tmp_path / ".good.json.part").exists()
