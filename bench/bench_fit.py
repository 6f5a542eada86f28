"""`cranehil fit` as a user waits for it: a whole process fitting the plan's 6-minute log (goal: 2 minutes in
< 60 s), against a baseline in the same run: python-can reading the same log's machine bus and cantools
decoding every frame (what the user's own script would cost before fitting anything).

The log is the whole fit plan (both configurations, so its releases at two extension lengths give the beams'
and the oil's stiffness, whose impulse tests run on a local Dask cluster), run once on the emulated crane
(seed 7, tolerance 2) and exported as a candump log of the machine bus.
"""

import tempfile
import time
from pathlib import Path

import can
import cantools

from cranehil.dbc import MACHINE_DBC
from cranehil.model.crane import load_crane
from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.rig.scenario import scenario_from_text
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.tools.crane_fit import plan
from cranehil.tools.export import export

from .bench_cli import CRANEHIL, _timed


def _plan_log(tmp: Path) -> tuple[Path, float]:
    text = plan.plan_text(load_crane("hmf680"), "hmf680")
    scenario = scenario_from_text(text, "plan.toml", ["seed=7", "plant.tolerance=2"])
    out = tmp / "plan.mcap"
    run_scenario(scenario, RunOptions(out=out, writer_process=False))
    log = tmp / "machine.log"
    export(LogFrames(out, FrameFilter(buses={"machine"})), log)
    return log, scenario.duration_s


def _decode_all(path: Path) -> int:
    db = cantools.database.load_file(str(MACHINE_DBC))
    n = 0
    for msg in can.LogReader(str(path)):
        try:
            db.decode_message(msg.arbitration_id, msg.data)
            n += 1
        except (KeyError, ValueError, cantools.database.errors.DecodeError):
            pass
    return n


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        log, seconds = _plan_log(Path(tmp))
        t0 = time.perf_counter()
        frames = _decode_all(log)
        base = time.perf_counter() - t0
        print(f"log: {seconds:.0f} s of machine bus; baseline python-can + cantools decode of its {frames} "
              f"frames: {base:.2f} s")
        wall = _timed([CRANEHIL, "fit", str(log), "--out", str(Path(tmp) / "fitted.toml")])
        print(f"cranehil fit, whole process: {wall:.2f} s ({wall / base:.2f}x the baseline; goal < 60 s)")
