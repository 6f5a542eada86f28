"""A faulted run end to end: the fault is on its own MCAP channel, it changes what the valves do, and
re-simulating the recording reproduces it frame for frame."""

import json

import pytest
from mcap.reader import make_reader

from cranehil.rig.operator.bundled import SUITE_DIR
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.resim import resimulate
from tests.rig.recording.recorded import decoded

SHORT = ["path.legs_m=[[0.6, 0.0]]", "settle_s=0.5"]
DROP = str(SUITE_DIR / "command-drop.toml")   # AuxValveCommand_3 lost from 4 s to 6 s


def _valve_modes(path) -> list[tuple[float, int]]:
    return [(t / 1e9, values["Mode"]) for t, values in decoded(path, "/machine/ValveStatus_3")]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("faulted") / "drop.mcap"
    result = run_scenario(load_scenario(DROP, SHORT), RunOptions(out=out))
    return out, result


def test_the_fault_has_its_own_channel(recorded):
    path, _ = recorded
    with open(path, "rb") as f:
        faults = [(m.log_time, json.loads(m.data)) for _, c, m in make_reader(f).iter_messages(topics=["/faults"])]
    assert faults == [(4_000_000_000, {"index": 0, "kind": "frame_drop", "target": "AuxValveCommand_3",
                                        "start_s": 4.0, "end_s": 6.0, "params": {"probability": 1.0}})]


def test_the_fault_puts_the_valve_in_fail_safe_and_a_run_without_it_does_not(recorded, tmp_path):
    path, result = recorded
    assert all(result["passed"].values()), result
    failsafe = [t for t, mode in _valve_modes(path) if mode == 2]   # ValveMode.FailSafe
    assert failsafe and 4.1 <= failsafe[0] <= 4.25
    clean = tmp_path / "clean.mcap"
    run_scenario(load_scenario(DROP, [*SHORT, "faults=[]", "expect=[]"]), RunOptions(out=clean))
    assert all(mode != 2 for _, mode in _valve_modes(clean))


def test_resimulating_a_faulted_recording_reproduces_it(recorded):
    path, _ = recorded
    result = resimulate(path, "plant")
    assert result.passed and not result.counts and all(d.max_abs == 0.0 for d in result.signals)
