"""Simulated seconds per wall second of the in-process rectangle run (lockstep, recording to MCAP).

Three runs of the same scenario, after a short warm-up (numba's cache loaded):
recording with the writer process (the default), recording in this process,
and the baseline without a recorder; each gives the run loop's rate (the
ticks alone) and the whole call's (building the nodes, opening and finishing
the file). Then the memory of a 10-minute simulated run as it goes, and the
real-time mode's cycle lateness.
"""

import os
import tempfile
import time
from pathlib import Path

from cranehil.rig import assembly
from cranehil.rig.recorder import RecorderNode
from cranehil.rig.scenario import load_scenario


def _run(out: Path, recorder: str) -> tuple[float, float, float, int]:
    """(simulated s, run-loop wall s, whole-call wall s, frames) with recorder "process", "inline" or "none"."""
    scenario = load_scenario("rectangle")
    real_build, real_recorder = assembly.build_nodes, assembly.RecorderNode

    def build_without_recorder(*args, **kwargs):
        nodes, operator, rec = real_build(*args, **kwargs)
        rec.close()
        return [n for n in nodes if n is not rec], operator, rec

    if recorder == "none":
        assembly.build_nodes = build_without_recorder
    elif recorder == "inline":
        assembly.RecorderNode = lambda *args, **kwargs: RecorderNode(*args, background=False, **kwargs)
    try:
        t = time.perf_counter()
        result = assembly.run_scenario(scenario, assembly.RunOptions(out=out))
        whole = time.perf_counter() - t
    finally:
        assembly.build_nodes, assembly.RecorderNode = real_build, real_recorder
    return result["sim_time_s"], result["wall_time_s"], whole, result["frames"]["machine"] + result["frames"]["rig"]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        assembly.run_scenario(load_scenario("rectangle", ["path.legs_m=[[0.05, 0.0]]", "path.pause_s=0"]),
                              assembly.RunOptions(out=Path(tmp) / "warm-up.mcap"))
        runs = {kind: _run(Path(tmp) / f"{kind}.mcap", kind) for kind in ("process", "inline", "none")}
        size = (Path(tmp) / "process.mcap").stat().st_size
    base_sim, base_loop, _, _ = runs["none"]
    labels = {"process": "recording, writer process", "inline": "recording in this process",
              "none": "baseline, no recorder"}
    for kind, (sim, loop, whole, frames) in runs.items():
        print(f"rectangle in process, {labels[kind]:26s} {sim:.1f} s simulated: run loop {loop:.2f} s = "
              f"{sim / loop:5.1f}x real time, whole call {whole:.2f} s = {sim / whole:5.1f}x; "
              f"speed / baseline {(sim / loop) / (base_sim / base_loop):.2f}"
              + (f" ({frames} frames, {frames / loop:,.0f} frames/s, MCAP {size / 1e6:.1f} MB)"
                 if kind == "process" else ""))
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
