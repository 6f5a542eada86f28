"""Real-time mode over 10 minutes of 10 ms cycles with recording, on the wall clock (goal: lateness p99 <= 1 ms, no
cycle missed): the ten-minute line of `bench rig`, with the garbage collections of the run that took more than
3 ms counted, the usual cause of a missed cycle. Ten minutes of wall time: run it on its own (`python -m bench
realtime`), not in CI."""

import gc
import tempfile
import time
from pathlib import Path

from cranehil.rig.system import assembly

from .bench_rig import ten_minute_line


def main() -> None:
    slow: list[tuple[int, float, bool]] = []   # (generation, s, automatic: start-up or finish)
    started: dict[str, float] = {}

    def timed(phase: str, info: dict) -> None:
        if phase == "start":
            started["t"] = time.perf_counter()
        elif "t" in started and time.perf_counter() - started["t"] > 0.003:
            slow.append((info["generation"], time.perf_counter() - started["t"], gc.isenabled()))

    gc.callbacks.append(timed)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            r = assembly.run_scenario(ten_minute_line(), assembly.RunOptions(out=Path(tmp) / "rt.mcap", realtime=True))
    finally:
        gc.callbacks.remove(timed)
    print(f"real time, {r['sim_time_s']:.0f} s line with recording, {r['ticks']} cycles of 10 ms: "
          f"{r['missed_cycles']} missed (a wake-up more than a cycle late misses the deadlines it passed), "
          f"later than 1/5/10 ms: {r['late_over_1ms']}/{r['late_over_5ms']}/{r['late_over_10ms']}, "
          f"lateness p99 {r['p99_lateness_s'] * 1e3:.2f} ms, max {r['max_lateness_s'] * 1e3:.2f} ms; "
          "garbage collections over 3 ms: "
          + (", ".join(f"generation {g} {d * 1e3:.0f} ms" + (" (outside the cycles)" if automatic else "")
                       for g, d, automatic in slow) or "none"))
