"""Simulated seconds per wall second of the rectangle run (lockstep, recording to MCAP), as a user waits for it
and in process.

First `cranehil run rectangle` as a whole process timed from outside
(start-up, numba's cache, building the nodes, the writer process, finishing
the file: median of 5, interleaved with the baseline), against `python -c "import can, cantools"` in the
same run (goal >= 20x real time). Then three runs of the same scenario in
this process, after a short warm-up (numba's cache loaded):
recording with the writer process (the default), recording in this process,
and the baseline without a recorder; each gives the run loop's rate (the
ticks alone) and the whole call's (building the nodes, opening and finishing
the file). Then the memory of a 10-minute simulated run as it goes (a
`cranehil run` of its own, as a user starts it), and the real-time mode's
cycle lateness.
"""

import contextlib
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cranehil.rig.scenario import Scenario, load_scenario
from cranehil.rig.system import assembly


def _run(out: Path, recorder: str) -> tuple[float, float, float, int]:
    """(simulated s, run-loop wall s, whole-call wall s, frames recorded) with recorder "process" (the writer in
    a forked process), "inline" (writing in this process) or "none" (no recorder built, no file)."""
    options = assembly.RunOptions(out=out, record=recorder != "none", writer_process=recorder == "process")
    t = time.perf_counter()
    result = assembly.run_scenario(load_scenario("rectangle"), options)
    whole = time.perf_counter() - t
    return result["sim_time_s"], result["wall_time_s"], whole, sum(result.get("frames", {}).values())


def _wall(cmd: list[str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return time.perf_counter() - t0, out


def whole_process() -> None:
    """`cranehil run rectangle --json` from outside the process, median (and range) of 5, after one untimed run,
    against the baseline's median of 5 measured in between: this machine's timing wanders by 10 % from run to
    run."""
    cranehil = str(Path(sys.executable).with_name("cranehil"))
    walls, bases, outs = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [cranehil, "run", "rectangle", "--json", "--out", str(Path(tmp) / "rect.mcap")]
        _wall(cmd)   # numba's and the DBC's caches and the OS's file cache warm, as for a user's second run
        for _ in range(5):
            seconds, out = _wall(cmd)
            walls.append(seconds)
            outs.append(out)
            bases.append(_wall([sys.executable, "-c", "import can, cantools"])[0])
    wall, base = statistics.median(walls), statistics.median(bases)
    sim = json.loads(outs[0])["sim_time_s"]
    print(f"cranehil run rectangle, whole process: {wall:.2f} s (range {min(walls):.2f}-{max(walls):.2f}) for "
          f"{sim:.0f} s simulated = {sim / wall:.1f}x real time (goal >= 20x); baseline python -c "
          f"'import can, cantools' {base:.2f} s, ratio {wall / base:.1f}")


def main() -> None:
    whole_process()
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


def _memory_mb(pid: int) -> tuple[float, float]:
    """(resident, private) memory of a process, MB: a forked child shares most of its pages with its parent."""
    fields = {}
    with open(f"/proc/{pid}/smaps_rollup") as f:
        for line in f:
            name, _, rest = line.partition(":")
            if name in ("Rss", "Private_Clean", "Private_Dirty"):
                fields[name] = int(rest.split()[0]) / 1e3
    return fields["Rss"], fields["Private_Clean"] + fields["Private_Dirty"]


TEN_MINUTE_LINE = ["path.legs_m=[" + ", ".join(["[1.5, 0.0], [-1.5, 0.0]"] * 18) + "]", "path.pause_s=1.0",
                   "path.speed_m_s=0.1"]   # the line scenario back and forth for 579 s


def ten_minute_line() -> Scenario:
    """The line scenario back and forth for 579 s."""
    return load_scenario("line", TEN_MINUTE_LINE)


def _writer(pid: int) -> int:
    """The recording's writer among the children of process `pid`: the one forked (the same command line), not
    started (StopIteration while there is none)."""
    children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    own = Path(f"/proc/{pid}/cmdline").read_bytes()
    return next(int(c) for c in children if Path(f"/proc/{c}/cmdline").read_bytes() == own)


def long_run_memory() -> None:
    """A 10-minute simulated run (a line back and forth, recorded) as a user starts it, `cranehil run` in a
    process of its own: resident memory of the run's process and of the recorder's writer process, and of
    both (the run's resident pages and the writer's private ones: what the pair's proportional memory is when
    no other process maps the same libraries, as this one does numba's), sampled from outside every 0.2 s."""
    cranehil = str(Path(sys.executable).with_name("cranehil"))
    samples: list[tuple[float, float, float]] = []   # (rss, rss of the writer, both)
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [cranehil, "run", "line", *(a for s in TEN_MINUTE_LINE for a in ("--set", s)), "--json",
               "--out", str(Path(tmp) / "long.mcap")]
        with subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True) as proc:
            while proc.poll() is None:
                with contextlib.suppress(OSError, StopIteration):   # not started yet, or ending
                    writer = _writer(proc.pid)
                    (rss, _), (w_rss, w_private) = _memory_mb(proc.pid), _memory_mb(writer)
                    samples.append((rss, w_rss, rss + w_private))
                time.sleep(0.2)
            if proc.returncode != 0:
                raise SystemExit(f"{' '.join(cmd)}: exit status {proc.returncode}")
            sim = json.loads(proc.stdout.read().splitlines()[-1])["sim_time_s"]
    early = samples[min(15, len(samples) - 1)]
    for i, what in enumerate(("the run's process, resident", "the writer process, resident",
                              "both (the run's resident + the writer's private)")):
        series = [s[i] for s in samples]
        print(f"long run, {sim:.0f} s simulated, {what}: {early[i]:.0f} MB after 3 s wall, "
              f"{series[-1]:.0f} MB at the end, peak {max(series):.0f} MB (growth {series[-1] - early[i]:+.0f} MB)"
              + (" (goal <= 200 MB)" if i == 2 else ""))


def realtime_jitter() -> None:
    """Real-time mode on the wall clock: missed cycles and cycle lateness over a rectangle (~40 s)."""
    with tempfile.TemporaryDirectory() as tmp:
        result = assembly.run_scenario(load_scenario("rectangle"),
                                       assembly.RunOptions(out=Path(tmp) / "rt.mcap", realtime=True))
    print(f"real time, rectangle, {result['ticks']} cycles of 10 ms: {result['missed_cycles']} missed, later than "
          f"1/5/10 ms: {result['late_over_1ms']}/{result['late_over_5ms']}/{result['late_over_10ms']}, "
          f"lateness p99 {result['p99_lateness_s'] * 1e3:.2f} ms, max {result['max_lateness_s'] * 1e3:.2f} ms")
