"""The process supervisor on real child processes: readiness, a dying node named with its status, the recorder
stopped last, the operator's metrics line; and `cranehil up`'s refusals."""

import signal
import sys
import time

import pytest

from cranehil.cli import main
from cranehil.commands.up import emulated_nodes
from cranehil.rig.system.node_names import joined_nodes
from cranehil.rig.system.supervisor import NodeDied, Supervisor

CHILD = r'''
import signal, sys, time, json
name, mode = sys.argv[1], sys.argv[2]
log = sys.argv[3]
def term(*_):
    with open(log, "a") as f:
        f.write(f"{name} {time.monotonic()}\n")
    sys.exit(0)
signal.signal(signal.SIGTERM, term)
print(f"ready {name}", flush=True)
if mode == "die":
    time.sleep(0.3)
    sys.exit(7)
if mode == "metrics":
    print(json.dumps({"metrics": {"x": 1.5}}), flush=True)
    sys.exit(0)
while True:
    time.sleep(0.05)
'''


def spawn(tmp_path, modes):
    log = tmp_path / "stopped.log"
    return Supervisor(lambda name: [sys.executable, "-c", CHILD, name, modes.get(name, "run"), str(log)],
                      list(modes)), log


def test_a_child_that_dies_is_named_with_its_exit_status(tmp_path):
    sup, _ = spawn(tmp_path, {"Plant": "run", "Valve2": "die"})
    try:
        sup.wait_ready(30)
        deadline = time.monotonic() + 10
        with pytest.raises(NodeDied, match=r"node Valve2 died \(exit status 7\)"):
            while time.monotonic() < deadline:
                sup.check()
                time.sleep(0.05)
    finally:
        statuses = sup.stop(grace_s=5)
    assert statuses == {"Plant": 0, "Valve2": 7}


def test_stop_ends_the_recorder_last_and_collects_the_metrics(tmp_path):
    sup, log = spawn(tmp_path, {"Recorder": "run", "Plant": "run", "Operator": "metrics"})
    sup.wait_ready(30)
    assert sup.wait(10)["Operator"] == 0
    assert sup.result("Operator") == {"metrics": {"x": 1.5}}
    statuses = sup.stop(grace_s=5)
    assert statuses == {"Recorder": 0, "Plant": 0, "Operator": 0}
    order = [line.split()[0] for line in log.read_text().splitlines()]
    assert order == ["Plant", "Recorder"]


def test_a_killed_child_is_reported_as_killed():
    sup = Supervisor(lambda name: [sys.executable, "-c", "import time; print('ready X', flush=True); time.sleep(60)"],
                     ["X"])
    try:
        sup.wait_ready(30)
        sup.children["X"].proc.send_signal(signal.SIGKILL)
        sup.children["X"].proc.wait(10)
        time.sleep(0.1)
        with pytest.raises(NodeDied, match=r"node X died \(killed by signal 9\)"):
            sup.check()
    finally:
        sup.stop(grace_s=2)


def test_not_ready_in_time_names_the_late_nodes():
    sup = Supervisor(lambda name: [sys.executable, "-c", "import time; time.sleep(30)"], ["Controller"])
    try:
        with pytest.raises(TimeoutError, match=r"nodes not ready within 0\.5 s: Controller"):
            sup.wait_ready(0.5)
    finally:
        sup.stop(grace_s=2)


def test_emulated_node_groups_and_refusals(capsys):
    assert emulated_nodes("plant,valves") == ["Plant", "Valve0", "Valve1", "Valve2", "Valve3"]
    assert emulated_nodes("Valve2, recorder") == ["Valve2", "Recorder"]
    with pytest.raises(ValueError, match="unknown node 'pump'"):
        emulated_nodes("plant,pump")
    assert main(["up", "rectangle", "--bus", "socketcan:vcan0", "--rig-bus", "socketcan:vcan1",
                 "--emulate", "plant,controller,operator,recorder"]) == 2
    assert "lockstep needs every node emulated or joined (Valve0, Valve1, Valve2, Valve3 would be real hardware" \
        in capsys.readouterr().err
    up = ["up", "rectangle", "--bus", "socketcan:vcan0", "--rig-bus", "socketcan:vcan1"]
    assert main([*up, "--join", "Controller", "--realtime"]) == 2
    assert "--join takes part in lockstep" in capsys.readouterr().err
    assert main([*up, "--join", "Pump"]) == 2
    assert "--join: Pump: name nodes of Plant" in capsys.readouterr().err
    assert main([*up, "--emulate", "plant,valves,controller,operator", "--realtime", "--set",
                 "expect=[{tool_excursion_min_m=0.1}]"]) == 2
    assert "[[expect]] are judged from the recording: emulate the recorder" in capsys.readouterr().err


def test_joined_nodes_keep_the_judges_of_a_run_in_one_process():
    assert joined_nodes("Controller, Valve1") == ("Valve1", "Controller")   # in the rig's order
    assert joined_nodes("Operator") == ("Operator",)   # cranehil up judges from the recording
    with pytest.raises(ValueError, match=r"--join: Operator: .*the operator and the recorder judge the run"):
        joined_nodes("Operator", in_process=True)
    with pytest.raises(ValueError, match="--join: no node"):
        joined_nodes(" , ")
