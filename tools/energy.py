"""The redundancy strategies compared on energy, as Münzer §6.4 did: four paths, both directions, eight runs each.

Each run is a bundled `line` scenario with the path's legs (stops at the
corners, |a| ≤ 1 m/s² from the controller's cap and ramp rule) at 0.2 m/s from
the same start, run on the rig in lockstep; its cost is the energy a
load-sensing variable pump would have delivered (pump pressure times the flow
the sections draw, integrated: §6.4.1), as the plant reports it on the rig bus.
The thesis gives its paths A-D only as a figure (fig. 6.4); these four span the
same kinds of motion: radial, vertical, diagonal and a stepped path.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

START_M = (5.0, -0.5)
SPEED_M_S = 0.2
PATHS = {"A": [(3.0, 0.0)], "B": [(0.0, 2.0)], "C": [(2.0, 1.5)], "D": [(1.5, 0.0), (0.0, 1.5), (1.5, 0.0)]}
STRATEGIES = ("ElbowExtension", "MinNormJoint", "MinNormActuator", "MinForce")
THESIS_KJ = {"ElbowExtension": 878.19, "MinNormJoint": 1009.1, "MinNormActuator": 1041.7, "MinForce": 1064.2}


@dataclass(frozen=True)
class Run:
    strategy: str
    path: str
    reverse: bool

    @property
    def name(self) -> str:
        return f"{self.path}{'-' if self.reverse else '+'}"

    def overrides(self) -> list[str]:
        legs = PATHS[self.path]
        start = START_M
        if self.reverse:  # start at the far end and come back along the same legs
            start = (START_M[0] + sum(dx for dx, _ in legs), START_M[1] + sum(dy for _, dy in legs))
            legs = [(-dx, -dy) for dx, dy in reversed(legs)]
        leg_text = ", ".join(f"[{dx}, {dy}]" for dx, dy in legs)
        return [f"strategy='{self.strategy}'", f"path.legs_m=[{leg_text}]", f"path.speed_m_s={SPEED_M_S}",
                "path.pause_s=1.0", f"start.x_m={start[0]}", f"start.y_m={start[1]}", "shoulder_deg=30.0",
                "load_kg=0.0", "settle_s=1.0"]


def runs(strategies: tuple[str, ...] = STRATEGIES, paths: tuple[str, ...] = tuple(PATHS)) -> list[Run]:
    return [Run(s, p, r) for s in strategies for p in paths for r in (False, True)]


def run_one(run: Run, out_dir: str | None = None) -> tuple[Run, float, float]:
    """(run, pump energy J, path error RMS m), recorded (in this process) into `out_dir` if given."""
    from cranehil.rig.scenario import load_scenario  # the rig loads where it runs: in a worker
    from cranehil.rig.system.assembly import RunOptions, run_scenario
    out = Path(out_dir) / f"{run.strategy}-{run.name}.mcap" if out_dir else None
    result = run_scenario(load_scenario("line", run.overrides()),
                          RunOptions(out=out, record=out is not None, writer_process=False))
    return run, float(result["pump_energy_j"]), float(result["path_error_rms_m"])


def compare(plan: list[Run], out_dir: Path | None = None, workers: int | None = None, scheduler: str | None = None,
            progress: Callable[[Run], None] | None = None) -> dict[str, dict[str, tuple[float, float]]]:
    """strategy → run name → (energy J, path error RMS m), one Dask task a run (`tools/batch`)."""
    from cranehil.tools.batch import batch, values
    outcomes = batch(functools.partial(run_one, out_dir=str(out_dir) if out_dir else None), plan, workers=workers,
                     scheduler=scheduler, progress=(lambda o: progress(plan[o.index])) if progress else None)
    table: dict[str, dict[str, tuple[float, float]]] = {}
    for run, energy, rms in values(outcomes, lambda i: f"{plan[i].strategy} {plan[i].name}"):
        table.setdefault(run.strategy, {})[run.name] = (energy, rms)
    return table


def ranking(table: dict[str, dict[str, tuple[float, float]]]) -> list[tuple[str, float]]:
    """Strategies by total energy (J), cheapest first."""
    totals = {s: sum(e for e, _ in rows.values()) for s, rows in table.items()}
    return sorted(totals.items(), key=lambda kv: kv[1])
