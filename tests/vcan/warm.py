"""The numba kernels every node process of the SocketCAN tests needs, compiled once into numba's cache.

The test VM's CPU (qemu's TCG `max`) is not the host's, so a kernel cached for the host's CPU is compiled again
in the guest, about 13 times slower (3 min for the plant alone). The guest runs numba for its generic x86-64
CPU (vm.py sets NUMBA_CPU_NAME=generic), and `make test` first compiles the same kernels for that CPU on the
host (`NUMBA_CPU_NAME=generic python -m tests.vcan.warm`), into the `__pycache__` the guest reads through its
overlay of the host's files: there the session's fixture finds them cached. Run anywhere else, the same call
compiles them for the CPU at hand.
"""

import tempfile
from pathlib import Path


def warm(folder: Path) -> None:
    """A short line run and its judging: the plant's kernels and the recording's columns."""
    from cranehil.rig.scenario import load_scenario
    from cranehil.rig.system.assembly import RunOptions, run_scenario
    from cranehil.tools.judge import judge_recording
    out = folder / "line.mcap"
    scenario = load_scenario("line", ["path.legs_m=[[0.02, 0.0]]", "path.pause_s=0", "lead_in_s=0.1", "settle_s=0.1"])
    run_scenario(scenario, RunOptions(out=out, writer_process=False))
    judge_recording(out, scenario)


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        warm(Path(tmp))
