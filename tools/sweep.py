"""Parameter sweeps: the runs of a grid, a seeded random sample and a list of seeds, and one run as a table row.

A sweep is the cartesian product of its grids (each `KEY=V1,V2,...`, the
values as `--set` takes them), its random sample (`samples` draws, each of
every `KEY=LOW:HIGH` uniformly from a generator seeded by `sample_seed`) and
its seeds, over one scenario with fixed `--set` overrides. Every run is
checked (its scenario loaded with its overrides) before any is started. A run
records in its own process (no writer process of its own, so the runs share
the cores fairly) and only when its MCAP is kept.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cranehil.config import ConfigError
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario

SEED_MAX = 2**32 - 1
HOUSEKEEPING = ("scenario", "seed", "passed", "frames", "mcap", "wall_time_s", "ticks")   # in a row, but not metrics


def split_values(text: str) -> list[str]:
    """`a,[1, 2],"x,y"` → its top-level comma-separated values (commas inside brackets or quotes stay)."""
    values, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            values.append(text[start:i].strip())
            start = i + 1
    values.append(text[start:].strip())
    return values


def parse_grid(text: str) -> tuple[str, list[str]]:
    key, sep, values = text.partition("=")
    parts = split_values(values) if sep else []
    if not key.strip() or not parts or any(not v for v in parts):
        raise ConfigError(f"--grid {text!r} must look like KEY=V1,V2,... (no empty value)")
    return key.strip(), parts


def parse_range(text: str) -> tuple[str, tuple[float, float]]:
    key, sep, span = text.partition("=")
    lo, colon, hi = span.partition(":")
    try:
        bounds = (float(lo), float(hi))
    except ValueError:
        bounds = (math.nan, math.nan)
    if not key.strip() or not sep or not colon or not all(map(math.isfinite, bounds)) or bounds[0] > bounds[1]:
        raise ConfigError(f"--random {text!r} must look like KEY=LOW:HIGH with finite LOW <= HIGH")
    return key.strip(), bounds


def parse_seeds(text: str) -> list[int]:
    try:
        seeds = [int(v) for v in split_values(text)]
    except ValueError:
        seeds = []
    if not seeds or any(not 0 <= s <= SEED_MAX for s in seeds):
        raise ConfigError(f"--seed-list {text!r} must be integers in 0..{SEED_MAX}, comma-separated")
    return seeds


@dataclass
class SweepPlan:
    scenario: str
    sets: list[str] = field(default_factory=list)
    grid: dict[str, list[str]] = field(default_factory=dict)
    seeds: list[int] | None = None   # None: the scenario's own seed
    random: dict[str, tuple[float, float]] = field(default_factory=dict)
    samples: int = 0
    sample_seed: int = 0

    def points(self) -> list[dict[str, str]]:
        """Every run's swept keys and their values (as `--set` text), grid first, then sample, then seed."""
        grid = [dict(zip(self.grid, combo, strict=True)) for combo in itertools.product(*self.grid.values())]
        draws = [{}]
        if self.random:
            rng = np.random.default_rng([self.sample_seed, 0x5EE9])
            draws = [{k: repr(float(rng.uniform(lo, hi))) for k, (lo, hi) in self.random.items()}
                     for _ in range(self.samples)]
        seeds = [{"seed": str(s)} for s in self.seeds] if self.seeds is not None else [{}]
        return [{**g, **d, **s} for g, d, s in itertools.product(grid, draws, seeds)]


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep, as a worker gets it."""

    scenario: str
    overrides: tuple[str, ...]
    params: dict[str, str]    # the seed and the swept keys' values
    mcap: str | None = None   # where to keep its recording; None: record nothing


def plan_runs(plan: SweepPlan, mcap_dir: Path | None = None) -> list[SweepRun]:
    """The runs of `plan`, each checked by loading its scenario (a bad key or value raises ConfigError naming
    it, before anything runs)."""
    runs = []
    for i, point in enumerate(plan.points()):
        overrides = (*plan.sets, *(f"{k}={v}" for k, v in point.items()))
        try:
            scenario = load_scenario(plan.scenario, list(overrides))
        except ConfigError as exc:
            raise ConfigError(f"sweep run {i} ({', '.join(f'{k}={v}' for k, v in point.items())}): {exc}") from exc
        mcap = str(mcap_dir / f"run-{i:04d}-seed{scenario.seed}.mcap") if mcap_dir else None
        runs.append(SweepRun(plan.scenario, overrides, {"seed": str(scenario.seed), **point}, mcap))
    return runs


def run_point(run: SweepRun) -> dict:
    """Run one sweep run where it is called (a worker): its row, with its parameters, metrics and pass flags."""
    scenario = load_scenario(run.scenario, list(run.overrides))
    options = RunOptions(out=Path(run.mcap) if run.mcap else None, record=run.mcap is not None,
                         writer_process=False)
    result = run_scenario(scenario, options)
    metrics = {k: v for k, v in result.items() if k not in HOUSEKEEPING}
    return row(run, metrics, result["passed"], wall_time_s=result["wall_time_s"])


def row(run: SweepRun, metrics: dict, passed: dict[str, bool], *, error: str | None = None,
        wall_time_s: float | None = None) -> dict:
    """One run's row of the table: the same fields whether it ran (`metrics`, `passed`) or crashed (`error`)."""
    return {"params": dict(run.params), "metrics": metrics, "passed": passed,
            "ok": error is None and all(passed.values()), "error": error, "wall_time_s": wall_time_s,
            "mcap": run.mcap if error is None else None}
