"""The subcommands of `cranehil`: one module each (`register(subparsers)`, `main(args)`), imported only when run.

`cranehil --help` lists the commands from `SUMMARIES` without importing any of
them; `cranehil COMMAND ...` imports that command's module alone, and the
module imports what its work needs inside `main`, so that `--help` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
from collections.abc import Callable
from pathlib import Path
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
    "fit": "fit a crane file to a crane's own log (valves, pump, friction, payload, structure)",
    "recover": "recover a recording that was cut short (killed recorder, full disk)",
    "replay": "put a recording's frames back on a bus with their original timing",
    "resim": "re-simulate a recording with the current controller and diff the outputs",
    "export": "export a recording to BLF, ASC, candump log or CSV of decoded signals",
    "judge": "judge a recording after the fact against a scenario's bounds and expectations",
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


def check_output(flag: str, path: Path | None, *, folder: bool = False) -> None:
    """Refuse, before anything runs, an output `path` (a file, or with `folder` a folder) that cannot be written:
    a folder where a file is wanted (or the other way round), or under something that is not a writable folder.
    The error (ConfigError: exit 2) names `flag` and the path."""
    from cranehil.config import ConfigError
    if path is None:
        return
    if folder and path.exists() and not path.is_dir():
        raise ConfigError(f"{flag} {path}: exists and is not a folder")
    if not folder and path.is_dir():
        raise ConfigError(f"{flag} {path}: is a folder")
    where = path if folder and path.is_dir() else next((p for p in path.parents if p.exists()), Path())
    if not where.is_dir() or not os.access(where, os.W_OK | os.X_OK):
        raise ConfigError(f"{flag} {path}: cannot write in {where}"
                          + ("" if where.is_dir() else " (not a folder)"))


def _number_type(name: str, accept: Callable[[float], bool], rule: str) -> Callable[[str], float]:
    """An argparse type: a float that `accept`s, else an error that says `rule` (argparse names the option)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and accept(value)):
            raise argparse.ArgumentTypeError(f"must be {rule}, not {text!r}")
        return value
    parse.__name__ = name
    return parse


positive = _number_type("positive", lambda v: v > 0, "a finite number above 0")
non_negative = _number_type("non_negative", lambda v: v >= 0, "a finite number, 0 or more")


def count(text: str) -> int:
    """An argparse type: a whole number, 0 or more."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a whole number, 0 or more, not {text!r}")
    return value
