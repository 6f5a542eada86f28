"""A controller that cranehil did not write, on the rig: the reference outside controller (python-can and cantools
only) joins lockstep, drives the crane through a lever scenario, records the same run twice, and the suite's
basic reactions judge it: what it handles passes, the lost valve it was written without fails."""

from __future__ import annotations

import ast
import math
import subprocess
import sys

import can
import pytest

from cranehil.dbc.codec import bus_codecs
from cranehil.rig.faults.install import faults_on
from cranehil.rig.operator.bundled import SUITE_DIR
from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.suite import SuiteCase, run_case

from .outside_controller import CASES, ROOT, SOURCE, load, serving

pytestmark = pytest.mark.slow


def test_it_imports_nothing_of_cranehil():
    imported = [alias.name for node in ast.walk(ast.parse(SOURCE.read_text())) if isinstance(node, ast.Import)
                for alias in node.names]
    imported += [node.module for node in ast.walk(ast.parse(SOURCE.read_text()))
                 if isinstance(node, ast.ImportFrom) and node.module]
    assert "can" in imported and "cantools" in imported
    assert not [m for m in imported if m.split(".")[0] == "cranehil"]
    loaded = subprocess.run(
        [sys.executable, "-c", "import runpy, sys; runpy.run_path(sys.argv[1]); "
         "print(sorted(m for m in sys.modules if m.split('.')[0] == 'cranehil'))", str(SOURCE)],
        capture_output=True, text=True, check=True, cwd="/")
    assert loaded.stdout.strip() == "[]"


def _joined_run(scenario, buses, out=None) -> dict:
    return run_scenario(scenario, RunOptions(*buses, out=out, record=out is not None, join=("Controller",)))


def test_it_drives_a_lever_scenario_in_lockstep_and_twice_records_the_same_bytes(tmp_path):
    scenario = load_scenario(str(CASES / "lever-steps.toml"), [])
    with serving(runs=2) as buses:
        first = _joined_run(scenario, buses, tmp_path / "a.mcap")
        second = _joined_run(scenario, buses, tmp_path / "b.mcap")
    assert all(first["passed"].values()), first["passed"]
    moved = first["expectations"][0]
    assert moved["check"] == "tool_excursion_min_m" and moved["measured"] > 0.3   # the levers moved the crane
    assert len(first["residual_oscillations_m"]) == 2
    commands = LogFrames(tmp_path / "a.mcap", FrameFilter(messages={f"AuxValveCommand_{n}" for n in range(4)}))
    from_it = sum(m.arbitration_id & 0xFF == 0x20 for m in commands)
    assert from_it == 4 * (round(scenario.duration_s / 0.02) + 1)   # 4 valves every 20 ms, from 0 s to the end
    assert second["passed"] == first["passed"]
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_a_rig_without_the_controller_it_waits_for_stops_naming_it():
    scenario = load_scenario(str(CASES / "lever-steps.toml"), [])
    from cranehil.runtime.lockstep import LockstepTimeout
    with pytest.raises(LockstepTimeout, match=r"from Controller within 0.3 s \(Controller: joined from outside"):
        run_scenario(scenario, RunOptions("virtual:nobody-machine", "virtual:nobody-rig", record=False,
                                          join=("Controller",), join_timeout_s=0.3))


def _verdicts(result: dict) -> dict[str, dict]:
    return {c["check"].split(" ")[0]: c for c in result["checks"]}


@pytest.fixture(scope="module")
def suite_against_it() -> dict[str, dict]:
    """The lever fault cases run against the reference controller: each case with and without its faults."""
    files = sorted(CASES.glob("lever-*-*.toml"))
    results = {}
    with serving(runs=2 * len(files)) as buses:
        for path in files:
            case = SuiteCase(str(path), path.stem, buses=buses, join=("Controller",))
            results[path.stem] = run_case(case)
    return results


def test_the_reactions_it_has_pass_against_it(suite_against_it):
    for name in ("lever-deadman-release", "lever-operator-silent"):
        result = suite_against_it[name]
        assert result["passed"] and not result["vacuous"], (name, result["checks"])
    silent = _verdicts(suite_against_it["lever-operator-silent"])
    assert silent["dm1_spn"]["passed"] and silent["controller_mode"]["measured"] <= 0.3


def test_the_lost_valve_it_was_written_without_fails_with_a_clear_verdict(suite_against_it):
    result = suite_against_it["lever-valve-silent"]
    checks = _verdicts(result)
    assert not result["passed"]
    assert not checks["controller_mode"]["passed"] and math.isnan(checks["controller_mode"]["measured"])  # never
    assert not checks["motion_stops"]["passed"]   # it kept the elbow going with the extension valve lost


def test_the_same_cases_pass_with_cranehils_controller_so_the_suite_judges_the_controller():
    for path in sorted(CASES.glob("lever-*-*.toml")):
        result = run_case(SuiteCase(str(path), path.stem))
        assert result["passed"], (path.stem, result["checks"])


def test_its_wall_clock_mode_runs_from_the_command_line():
    done = subprocess.run([sys.executable, str(SOURCE), "--bus", "virtual:alone", "--duration", "0.2"],
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    refused = subprocess.run([sys.executable, str(SOURCE), "--bus", "virtual:alone", "--lockstep"],
                             capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and "--lockstep needs --rig-bus" in refused.stderr


@pytest.mark.parametrize(("case", "sets", "joined"), [
    ("controller-bus-off", [], "Controller"),    # its own interface bus-off
    ("command-drop", [], "Controller"),          # its commands, dropped as they are sent
    ("command-drop", ['faults=[{kind="frame_drop", target="Controller", at_s=4.0, for_s=1.0}]', "expect=[]",
                      "bounds.end_error_m=1"], "Controller"),   # every frame of the node
    ("babbling", [], "Controller"),              # a babbler beside it
    ("sensor-silent", [], "Plant"),              # the plant's sensors
])
def test_a_fault_that_would_act_in_a_joined_node_is_refused(case, sets, joined):
    from cranehil.config import ConfigError
    scenario = load_scenario(str(SUITE_DIR / f"{case}.toml"), sets)
    with pytest.raises(ConfigError, match=r"\[faults\[0\]\] \(\w+\) acts in a node joined from outside the rig"):
        run_scenario(scenario, RunOptions(record=False, join=(joined,)))


def test_a_fault_elsewhere_stays_with_a_joined_controller():
    for case in ("sensor-silent", "valve-silent", "operator-silent"):   # the plant's, a valve's, the operator's
        scenario = load_scenario(str(SUITE_DIR / f"{case}.toml"), [])
        assert faults_on(scenario.faults, ("Controller",), scenario.crane, bus_codecs()) == [], case


def test_joining_refuses_what_cannot_work(capsys):
    from cranehil.cli import main
    lever = str(CASES / "lever-steps.toml")
    assert main(["test", lever, "--join", "Controller"]) == 2   # the embedded bus of a worker process
    assert "--join: give --bus and --rig-bus that the joined program is on" in capsys.readouterr().err
    assert main(["test", lever, "--bus", "socketcan:vcan0"]) == 2
    assert "--bus/--rig-bus: only with --join" in capsys.readouterr().err
    assert main(["run", lever, "--join", "Recorder"]) == 2
    assert "the operator and the recorder judge the run" in capsys.readouterr().err
    assert main(["run", lever, "--join", "Controller", "--realtime"]) == 2
    assert "--join takes part in lockstep" in capsys.readouterr().err
    assert main(["run", lever, "--join", "Controller"]) == 2   # nobody else reaches the embedded bus
    assert "nothing else reaches the embedded bus" in capsys.readouterr().err
    named = ["--bus", "virtual:m", "--rig-bus", "virtual:r"]
    assert main(["run", lever, *named, "--join", "Controller", "--join-timeout", "0"]) == 2
    assert "--join-timeout 0: must be above 0 s" in capsys.readouterr().err
    assert main(["run", lever, "--join-timeout", "3"]) == 2
    assert "--join-timeout: only with --join" in capsys.readouterr().err
    up = ["up", str(SUITE_DIR / "controller-bus-off.toml"), "--bus", "socketcan:vcan0", "--rig-bus", "socketcan:vcan1"]
    assert main([*up, "--join", "Controller"]) == 2   # refused before any bus is opened
    assert "[faults[0]] (bus_off) acts in a node joined from outside the rig (Controller)" in capsys.readouterr().err


def _claim_frame(source: int, name: int) -> can.Message:
    return can.Message(arbitration_id=(0x18EEFF00 | source), data=name.to_bytes(8, "little"), is_extended_id=True)


def test_it_claims_its_address_and_yields_it_to_a_lower_name_as_j1939_81_says():
    ref = load()
    controller = ref.ReferenceController(ref.Machine(ROOT / "dbc" / "crane.dbc"))
    first = controller.tick(0)
    claim = first[0]
    assert claim.arbitration_id == 0x18EEFF20   # AddressClaimed, to everyone, from 0x20
    ours = int.from_bytes(claim.data, "little")
    decoded = stock_cantools().decode_message("AddressClaimed", claim.data)
    assert decoded["Reserved"] == 0 and decoded["IdentityNumber"] == ref.NAME["IdentityNumber"]
    request = stock_cantools().get_message_by_name("Request")
    asking = {dest: can.Message(arbitration_id=(0x18EA0000 | dest << 8 | 0xF9), is_extended_id=True,
                                data=request.encode({"RequestedPGN": 0xEE00})) for dest in (0xFF, 0x20, 0x80)}
    assert [f.arbitration_id for f in controller.receive(asking[0xFF], 10)] == [0x18EEFF20]
    assert [f.arbitration_id for f in controller.receive(asking[0x20], 10)] == [0x18EEFF20]
    assert controller.receive(asking[0x80], 10) == []   # a request to another node
    assert controller.receive(_claim_frame(0x81, ours - 1), 20) == []   # another address: no contest
    assert [f.arbitration_id for f in controller.receive(_claim_frame(0x20, ours + 1), 30)] == [0x18EEFF20]
    cannot = controller.receive(_claim_frame(0x20, ours - 1), 40)   # a lower NAME wins 0x20
    assert [f.arbitration_id for f in cannot] == [0x18EEFFFE] and int.from_bytes(cannot[0].data, "little") == ours
    assert controller.tick(40) == [] and controller.receive(asking[0xFF], 50) == []   # silent from then on


def stock_cantools():
    import cantools
    return cantools.database.load_file(ROOT / "dbc" / "crane.dbc")
