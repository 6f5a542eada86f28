"""Controllers cranehil did not write, on vcan0/vcan1: the reference outside controller (its own process, python-can
and cantools only) joined to the lockstep of `cranehil up` and of a run in one process, judged by the suite, and
a controller class as a node process of its own."""

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from tests.rig.recording.recorded import first_difference
from tests.rig.system.test_controller_node import controller_status_frames
from tests.tools.outside_controller import CASES, SOURCE
from tests.vcan.test_socketcan import HAVE_VCAN, kill_session, run_up
from tests.vcan.vm import IN_GUEST

pytestmark = [pytest.mark.vcan, pytest.mark.slow,
              pytest.mark.skipif(not HAVE_VCAN and not os.environ.get(IN_GUEST),
                                 reason="no vcan0/vcan1 (make test runs these in a VM)")]

LEVERS = str(CASES / "lever-steps.toml")
SHORT = ["steps.move_s=1.0", "steps.rest_s=1.5", "lead_in_s=0.5", "settle_s=0.5",
         "expect=[{tool_excursion_min_m=0.05}]"]   # a 1 s lever move: 0.12 m
BUSES = ["--bus", "socketcan:vcan0", "--rig-bus", "socketcan:vcan1"]


def _sets(sets: list[str]) -> list[str]:
    return [a for o in sets for a in ("--set", o)]


@contextmanager
def reference_controller(runs: int) -> Iterator[subprocess.Popen]:
    """The reference controller's own process, serving `runs` lockstep runs on vcan0/vcan1; it must have ended
    of itself once they are done, and is killed whatever happens (a process left on the bus would join the next
    test's runs as a second controller)."""
    proc = subprocess.Popen([sys.executable, str(SOURCE), *BUSES, "--lockstep", "--runs", str(runs)],
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        yield proc
        assert proc.wait(120) == 0, proc.stderr.read()
    finally:
        kill_session(proc.pid)


def _result(proc: subprocess.CompletedProcess) -> dict:
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def test_up_with_the_reference_controller_joined_records_what_one_process_records(tmp_path):
    split = tmp_path / "split.mcap"
    with reference_controller(runs=1):
        joined = _result(run_up(LEVERS, *_sets(SHORT), "--emulate", "plant,valves,operator,recorder", "--join",
                                "Controller", "--out", str(split), "--json"))
    assert joined["processes"] == 7 and joined["joined"] == ["Controller"] and all(joined["passed"].values())
    assert joined["expectations"][0]["measured"] > 0.05   # its levers moved the crane
    local = tmp_path / "local.mcap"
    with reference_controller(runs=1):
        done = subprocess.run([sys.executable, "-m", "cranehil", "run", LEVERS, *_sets(SHORT), *BUSES, "--join",
                               "Controller", "--out", str(local)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert first_difference(split, local) is None
    print(f"cranehil up with the reference controller joined: {joined['sim_time_s']:.2f} s simulated in "
          f"{joined['wall_time_s']:.2f} s ({joined['sim_time_s'] / joined['wall_time_s']:.2f}x)")


def test_the_suite_on_vcan_fails_the_joined_controller_on_the_lost_valve(tmp_path):
    with reference_controller(runs=1):
        done = subprocess.run([sys.executable, "-m", "cranehil", "test", str(CASES / "lever-valve-silent.toml"),
                               *BUSES, "--join", "Controller", "--no-vacuity-check", "--set", "settle_s=0.5", "--set",
                               "steps.rest_s=0.5", "--json"], capture_output=True, text=True, timeout=900)
        assert done.returncode == 1 and done.stdout, done.stderr[-3000:]   # it ran (before waiting on the other)
    (case,) = json.loads(done.stdout)["results"]
    failed = {c["check"].split(" ")[0] for c in case["checks"] if not c["passed"]}
    assert failed == {"controller_mode", "motion_stops"}, case["checks"]


def test_a_controller_class_runs_as_a_node_process_of_its_own(tmp_path):
    sets = [*SHORT, "controller_node='tests.rig.system.lever_controller:LeverController'"]
    local = tmp_path / "local.mcap"
    run_scenario(load_scenario(LEVERS, sets), RunOptions(out=local))
    split = tmp_path / "split.mcap"
    result = _result(run_up(LEVERS, *_sets(sets), "--out", str(split), "--json"))
    assert result["processes"] == 8 and all(result["passed"].values()), result
    print(f"cranehil up with a controller class as its own process: {result['sim_time_s']:.2f} s simulated in "
          f"{result['wall_time_s']:.2f} s ({result['sim_time_s'] / result['wall_time_s']:.2f}x)")
    assert first_difference(split, local) is None
    assert controller_status_frames(split) == 0   # the class was the controller process, not cranehil's
