"""Simulated seconds per wall second of the in-process rectangle run (lockstep, recording to MCAP).

The baseline in the same run is the same scenario with the recorder left out,
so the ratio shows what recording costs. Then the memory of a 10-minute
simulated run as it goes, and the real-time mode's cycle lateness.
"""

import os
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
    long_run_memory()
    realtime_jitter()


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def long_run_memory() -> None:
    """A 10-minute simulated run (a line back and forth, recorded): resident memory sampled as it goes."""
    legs = "[" + ", ".join(["[1.5, 0.0], [-1.5, 0.0]"] * 18) + "]"
    scenario = load_scenario("line", [f"path.legs_m={legs}", "path.pause_s=1.0", "path.speed_m_s=0.1"])
    samples = []
    real_run = assembly.LocalRunner.run_in_process

    def sampled(self, duration_s, until=None):
        t0 = time.perf_counter()

        def check():
            if time.perf_counter() - t0 > len(samples):   # once a wall second
                samples.append(_rss_mb())
            return until() if until else False
        return real_run(self, duration_s, check)

    assembly.LocalRunner.run_in_process = sampled
    try:
        with tempfile.TemporaryDirectory() as tmp:
            result = assembly.run_scenario(scenario, assembly.RunOptions(out=Path(tmp) / "long.mcap"))
    finally:
        assembly.LocalRunner.run_in_process = real_run
    early = samples[min(3, len(samples) - 1)]
    print(f"long run, {result['sim_time_s']:.0f} s simulated: resident memory {early:.0f} MB after 3 s wall, "
          f"{samples[-1]:.0f} MB at the end, peak {max(samples):.0f} MB (growth {samples[-1] - early:+.0f} MB)")


def realtime_jitter() -> None:
    """Real-time mode on the wall clock: missed cycles and cycle lateness over a rectangle (~40 s)."""
    with tempfile.TemporaryDirectory() as tmp:
        result = assembly.run_scenario(load_scenario("rectangle"),
                                       assembly.RunOptions(out=Path(tmp) / "rt.mcap", realtime=True))
    print(f"real time, rectangle, {result['ticks']} cycles of 10 ms: {result['missed_cycles']} missed, "
          f"lateness p99 {result['p99_lateness_s'] * 1e3:.2f} ms, max {result['max_lateness_s'] * 1e3:.2f} ms")
