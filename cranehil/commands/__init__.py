"""The subcommands of `cranehil`: one module each (`register(subparsers)`, `main(args)`), imported only when run.

`cranehil --help` lists the commands from `SUMMARIES` without importing any of
them; `cranehil COMMAND ...` imports that command's module alone, and the
module imports what its work needs inside `main`, so that `--help` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
from types import ModuleType

SUMMARIES = {
    "run": "run a scenario (lockstep, as fast as possible) and record it to MCAP",
    "up": "run the rig with one process per node on real buses (vcan0, can0, slcan)",
    "node": "run one rig node as its own process (cranehil up starts these)",
    "monitor": "live view of a bus: signals by node, cycle times, staleness, load, faults",
    "valve": "run one emulated smart valve (one process per valve)",
    "param": "read, change, commit, export or import a valve's parameters over the bus (service tool)",
    "calibrate": "calibrate a valve's flow characteristic (Münzer 3.3.1)",
    "identify": "natural frequency from impulse tests over a grid, against the estimate",
    "recover": "recover a recording that was cut short (killed recorder, full disk)",
    "replay": "put a recording's frames back on a bus with their original timing",
    "resim": "re-simulate a recording with the current controller and diff the outputs",
    "export": "export a recording to BLF, ASC, candump log or CSV of decoded signals",
    "analyze": "metrics, plots and an HTML report of a recording",
    "protocol": "bus load and protocol reference of the DBC files",
    "energy": "compare the redundancy strategies on energy over eight runs (Münzer 6.4)",
    "stability": "robust stability of the coupled joint loops over the envelope (Kharitonov)",
    "sweep": "run a scenario over grids, seeds or a random sample on a Dask cluster",
    "test": "run scenario files (default: the bundled fault suite) as a HIL test suite with JUnit verdicts",
}


def summary(name: str) -> str:
    """The command's one-line help, as `cranehil --help` lists it."""
    return SUMMARIES[name]


def load(name: str) -> ModuleType:
    """The module of the command `name`."""
    return importlib.import_module(f"{__name__}.{name}")


def cluster_options(parser: argparse.ArgumentParser) -> None:
    """`--workers N | --scheduler ADDRESS`: where a command's batch of runs goes (`tools/batch`)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="a local Dask cluster of N single-threaded worker processes (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
