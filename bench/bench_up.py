"""Simulated seconds per wall second of `cranehil up`: one process per node on vcan0/vcan1, lockstep (goal >= 5x).

The baseline in the same run is the same short scenario in one process on the
embedded virtual bus. It needs vcan0 and vcan1; where the kernel has no CAN,
run it in the test VM: `python -m tests.vcan.vm -- .venv/bin/python -m bench up`.
"""

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario

SCENARIO = ["line", "--set", "path.legs_m=[[0.3, 0.0]]", "--set", "lead_in_s=0.5", "--set", "settle_s=0.5"]


def main() -> None:
    if not (Path("/sys/class/net/vcan0").exists() and Path("/sys/class/net/vcan1").exists()):
        print("no vcan0/vcan1 here: run `python -m tests.vcan.vm -- .venv/bin/python -m bench up`")
        return
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        local = run_scenario(load_scenario(SCENARIO[0], SCENARIO[2::2]), RunOptions(out=Path(tmp) / "local.mcap"))
        local_wall = time.perf_counter() - t
        cmd = [sys.executable, "-m", "cranehil", "up", *SCENARIO, "--bus", "socketcan:vcan0", "--rig-bus",
               "socketcan:vcan1", "--out", str(Path(tmp) / "up.mcap"), "--json", "--ready-timeout", "900",
               "--tick-timeout", "120"]
        t = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600, check=False)
        up_total = time.perf_counter() - t
    if proc.returncode != 0:
        print(f"cranehil up failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
        return
    up = json.loads(proc.stdout.splitlines()[-1])
    sim = up["sim_time_s"]
    one, many = local["sim_time_s"] / local["wall_time_s"], sim / up["wall_time_s"]
    print(f"one process, virtual bus:  {local['sim_time_s']:.1f} s simulated, run loop {one:6.2f}x real time "
          f"(whole call {local_wall:.1f} s)")
    print(f"{up['processes']} processes on vcan0/vcan1: {sim:.1f} s simulated in {up['wall_time_s']:.1f} s = "
          f"{many:6.2f}x real time (with start-up {up_total:.1f} s)")
    print(f"ratio multi-process / one process: {many / one:.3f}")
