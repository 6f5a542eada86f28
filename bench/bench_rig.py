"""Simulated seconds per wall second of the in-process rectangle run (lockstep, recording to MCAP).

The baseline in the same run is the same scenario with the recorder left out,
so the ratio shows what recording costs.
"""

import tempfile
import time
from pathlib import Path

from cranehil.rig import assembly
from cranehil.rig.scenario import load_scenario


def _run(out: Path, record: bool) -> tuple[float, float, int]:
    scenario = load_scenario("rectangle")
    real_build = assembly.build_nodes

    def build_without_recorder(*args, **kwargs):
        nodes, operator, recorder = real_build(*args, **kwargs)
        recorder.close()
        return [n for n in nodes if n is not recorder], operator, recorder

    if not record:
        assembly.build_nodes = build_without_recorder
    try:
        t = time.perf_counter()
        result = assembly.run_scenario(scenario, assembly.RunOptions(out=out))
        wall = time.perf_counter() - t
    finally:
        assembly.build_nodes = real_build
    return result["sim_time_s"], wall, result["frames"]["machine"] + result["frames"]["rig"]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        sim, wall, frames = _run(Path(tmp) / "rec.mcap", record=True)
        sim0, wall0, _ = _run(Path(tmp) / "none.mcap", record=False)
        size = (Path(tmp) / "rec.mcap").stat().st_size
    print(f"rectangle, in process, recording: {sim:.1f} s simulated in {wall:.2f} s = {sim / wall:5.1f}x real time "
          f"({frames} frames, {frames / wall:,.0f} frames/s, MCAP {size / 1e6:.1f} MB)")
    print(f"baseline without the recorder:    {sim0:.1f} s simulated in {wall0:.2f} s = {sim0 / wall0:5.1f}x real time")
    print(f"ratio recording / baseline speed: {(sim / wall) / (sim0 / wall0):.2f}")
