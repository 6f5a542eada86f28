"""Start-up as a user waits for it: `cranehil --help` and `cranehil run --help` as whole processes (goal <= 0.3 s).

Medians of 5 wall times against a baseline in the same run: `python -c
"import can, cantools"`, what any CAN tool in Python pays before it does anything.
"""

import statistics
import subprocess
import sys
import time
from pathlib import Path

CRANEHIL = str(Path(sys.executable).with_name("cranehil"))
RUNS = 5


def _timed(cmd: list[str]) -> float:
    """Median wall time (s) of `cmd` run RUNS times."""
    walls = []
    for _ in range(RUNS):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


def main() -> None:
    base = _timed([sys.executable, "-c", "import can, cantools"])
    print(f"baseline python -c 'import can, cantools': {base:.3f} s")
    for args in (["--help"], ["run", "--help"]):
        wall = _timed([CRANEHIL, *args])
        print(f"cranehil {' '.join(args):12s} {wall:.3f} s ({wall / base:.2f}x the baseline; goal <= 0.3 s)")
