"""The SocketCAN tests' session. In the test VM numba cannot use the host's compiled kernels (they are for the
host's CPU; the guest's differs), and every process that starts cold compiles them again (3 min of the guest's
time for the plant alone): so they are compiled once, before the first test, into the guest's writable overlay,
where every node process of every test finds them. Python runs about 13 times slower in the guest: a Dask worker
process takes longer than Dask's default 30 s to import and connect, so the guest's processes get 3 minutes."""

import os
from pathlib import Path

import pytest

from tests.vcan.vm import IN_GUEST

if os.environ.get(IN_GUEST):   # inherited by every process a test starts (cranehil test's Dask workers)
    os.environ.setdefault("DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT", "180s")


@pytest.fixture(scope="session", autouse=True)
def compiled_in_the_guest(tmp_path_factory: pytest.TempPathFactory) -> None:
    if not os.environ.get(IN_GUEST):
        return
    from cranehil.rig.scenario import load_scenario
    from cranehil.rig.system.assembly import RunOptions, run_scenario
    from cranehil.tools.judge import judge_recording
    out = Path(tmp_path_factory.mktemp("warm")) / "line.mcap"
    scenario = load_scenario("line", ["path.legs_m=[[0.02, 0.0]]", "path.pause_s=0", "lead_in_s=0.1", "settle_s=0.1"])
    run_scenario(scenario, RunOptions(out=out, writer_process=False))   # the plant's kernels
    judge_recording(out, scenario)   # the recording's columns
