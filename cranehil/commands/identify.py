"""`cranehil identify`: impulse tests over the envelope, FFT frequency against the gain scheduler's estimate."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from cranehil.commands import check_output, cluster_options, summary
from cranehil.config import Config, ConfigError
from cranehil.runtime.strict_json import emit_json
from cranehil.tools.envelope import ENVELOPE

if TYPE_CHECKING:
    from cranehil.model.crane import CraneSpec


def floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None


def add_grid_options(p: argparse.ArgumentParser, grid: dict[str, tuple[float, ...]]) -> None:
    """One `--shoulder-deg 20,50`-style option per grid axis, defaulting to the grid's values."""
    for key, values in grid.items():
        p.add_argument(f"--{key.replace('_', '-')}", dest=key, type=floats, default=values,
                       help=f"grid values (default {','.join(str(v) for v in values)})")


def grid_of(args: argparse.Namespace, grid: dict[str, tuple[float, ...]]) -> tuple[dict[str, tuple[float, ...]], int]:
    """The grid the options ask for, and its number of points."""
    chosen = {key: getattr(args, key) for key in grid}
    return chosen, math.prod(len(values) for values in chosen.values())


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("identify", help=summary("identify"))
    p.add_argument("--crane", default="hmf680", help="crane set (bundled name or TOML path)")
    add_grid_options(p, ENVELOPE)
    p.add_argument("--seconds", type=float, default=10.0, help="strain record after each impulse")
    p.add_argument("--tolerance", type=float, default=1.0,
                   help="the plant as built: the spread's width (0: the data sheet exactly; default 1)")
    p.add_argument("--seed", type=int, default=1, help="which crane of the spread (default 1)")
    p.add_argument("--plant", action="append", default=[], metavar="KEY=VALUE",
                   help="a deviation of the plant as built, as under a scenario's [plant] table, e.g. "
                        "structure.extension_ei_scale=0.8 (repeatable)")
    p.add_argument("--write-model", type=Path, metavar="JSON",
                   help="write the fitted frequency factor for the controller (a scenario's controller_model)")
    p.add_argument("--plot", type=Path, metavar="PNG", help="write measured against estimated frequency")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    cluster_options(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from cranehil.model.crane import load_crane
    from cranehil.model.identified import IdentifiedModel
    from cranehil.progress import progress
    from cranehil.rig.plant.as_built import as_built
    from cranehil.rig.scenario import apply_override
    from cranehil.tools.batch import dask_client
    from cranehil.tools.identify import MIN_RECORD_S, frequency_scale, identify
    if not (math.isfinite(args.seconds) and args.seconds >= MIN_RECORD_S):
        raise ConfigError(f"--seconds {args.seconds:g}: the strain record must be a finite {MIN_RECORD_S:.2f} s "
                          "or more (a period of the lowest frequency looked for)")
    check_output("--write-model", args.write_model)
    check_output("--plot", args.plot)
    crane = load_crane(args.crane)
    grid, total = _checked_grid(grid_of(args, ENVELOPE)[0], crane)
    table: dict = {"tolerance": args.tolerance}
    for assignment in args.plant:
        apply_override(table, assignment)
    built = as_built(Config(table, "--plant", "plant"), args.seed)
    with progress(total, "test", "identify", disable=args.json) as bar, \
            dask_client(args.workers, args.scheduler) as client:
        rows = identify(crane, grid, args.seconds, progress=bar.update, built=built, client=client)
    if args.json:
        emit_json([{**r.__dict__, "error": r.error} for r in rows])
    else:
        print(f"{'shoulder':>8s} {'elbow':>6s} {'ext m':>6s} {'load':>5s} {'FFT Hz':>7s} {'est Hz':>7s} {'error':>7s}")
        for r in rows:
            print(f"{r.shoulder_deg:8.0f} {r.elbow_deg:6.0f} {r.extension_m:6.1f} {r.load_kg:5.0f} "
                  f"{r.measured_hz:7.2f} {r.estimate_hz:7.2f} {100 * r.error:+6.1f}%")
        worst = max(rows, key=lambda r: abs(r.error))
        print(f"{len(rows)} tests, {min(r.measured_hz for r in rows):.2f}-{max(r.measured_hz for r in rows):.2f} Hz, "
              f"worst error {100 * worst.error:+.1f}% at shoulder {worst.shoulder_deg:.0f}°, elbow "
              f"{worst.elbow_deg:.0f}°, {worst.extension_m:.1f} m, {worst.load_kg:.0f} kg")
    if args.plot:
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        _plot(rows, args.plot)
    if args.write_model:
        args.write_model.parent.mkdir(parents=True, exist_ok=True)
        IdentifiedModel(frequency_scale(rows), len(rows), crane.name).write(args.write_model)
    return 0


def _checked_grid(grid: dict[str, tuple[float, ...]], crane: CraneSpec) -> tuple[dict[str, tuple[float, ...]], int]:
    """The grid with every pose within the crane's joint ranges and every load within what it may lift (as a
    scenario's start and load are), before any test: a value the user gave outside them is refused; of a default
    axis (the HMF 680's envelope) only what the crane reaches is kept, and a locked joint sits where it is locked."""
    out = {}
    for key, values in grid.items():
        flag = f"--{key.replace('_', '-')}"
        if values is not ENVELOPE[key]:
            for value in values:
                _check_value(crane, key, value, flag)
            out[key] = values
            continue
        joint = None if key == "load_kg" else crane.joint(key.rsplit("_", 1)[0])
        if joint is not None and joint.locked:
            out[key] = (joint.minimum if key.endswith("_m") else math.degrees(joint.minimum),)
            continue
        out[key] = tuple(v for v in values if _fits(crane, key, v, flag))
        if not out[key]:
            raise ConfigError(f"{flag}: none of the default grid's values ({', '.join(f'{v:g}' for v in values)}) "
                              f"is within {crane.name}'s range: give its own")
    return out, math.prod(len(v) for v in out.values())


def _check_value(crane: CraneSpec, key: str, value: float, flag: str) -> None:
    from cranehil.rig.scenario import check_joint, check_load
    if key == "load_kg":
        check_load(value, crane, flag)
    else:
        check_joint(crane, key.rsplit("_", 1)[0], value, flag)


def _fits(crane: CraneSpec, key: str, value: float, flag: str) -> bool:
    try:
        _check_value(crane, key, value, flag)
    except ConfigError:
        return False
    return True


def _plot(rows, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 5))
    est = [r.estimate_hz for r in rows]
    ax.scatter(est, [r.measured_hz for r in rows], c=[r.load_kg for r in rows], cmap="viridis", s=14)
    top = max(max(est), max(r.measured_hz for r in rows)) * 1.05
    ax.plot([0, top], [0, top], "k--", lw=0.8)
    ax.plot([0, top], [0, 1.1 * top], "k:", lw=0.6)
    ax.plot([0, top], [0, 0.9 * top], "k:", lw=0.6)
    ax.set(xlabel="estimate, Münzer §2.5 (Hz)", ylabel="strain FFT after an impulse (Hz)", xlim=(0, top), ylim=(0, top))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
