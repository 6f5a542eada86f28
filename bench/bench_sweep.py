"""The sweep engine: the same 16 runs in a plain loop, and on Dask with one and with two workers (goal >= 1.6x).

The runs are the line scenario (45 s simulated, no recording) at seeds 1-16.
The plain loop calls `run_point` in this process; the Dask figures are whole
`batch` calls, the LocalCluster's start and stop included, as a user of
`cranehil sweep` waits for them. The engine's overhead per run is the one-worker
batch against the loop, start-up spread over the runs, and apart from it the
cluster's start and stop alone.
"""

import time

from cranehil.tools.batch import batch, dask_client
from cranehil.tools.sweep import SweepPlan, plan_runs, run_point

RUNS = 16


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _start_and_stop() -> None:
    with dask_client(workers=1):
        pass


def main() -> None:
    runs = plan_runs(SweepPlan("line", seeds=list(range(1, RUNS + 1))))
    run_point(runs[0])   # numba's cache loaded, as in a worker after its first run
    loop = _timed(lambda: [run_point(r) for r in runs])
    start_stop = _timed(_start_and_stop)
    one = _timed(lambda: batch(run_point, runs, workers=1))
    two = _timed(lambda: batch(run_point, runs, workers=2))
    print(f"sweep of {RUNS} line runs: plain loop {loop:.2f} s, Dask 1 worker {one:.2f} s, 2 workers {two:.2f} s; "
          f"speed-up 2 vs 1 worker {one / two:.2f}x (goal >= 1.6x), vs the loop {loop / two:.2f}x")
    print(f"engine overhead: {(one - loop) / RUNS * 1e3:.0f} ms a run with start-up spread over {RUNS} runs; "
          f"a cluster's start and stop alone {start_stop:.2f} s")
