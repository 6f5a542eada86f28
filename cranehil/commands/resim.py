"""`cranehil resim LOG.mcap`: re-run a recording with the current controller (and plant) and diff the outputs.

Prints the controller options changed (recorded value, new value), the
scenario's metrics and bound verdicts for the recording and for the
re-simulation side by side (plant mode: both judged by the same code from
their recordings), the signals whose difference exceeds their tolerance
(worst first, relative to the tolerance; `--all`: every compared signal), the
messages whose frame counts differ, and a summary. `--out FILE` keeps the
re-simulated run as a recording of its own. Exit status 0 when the
re-simulation reproduces the recording within the tolerances, 1 when it does
not: the check a regression test runs on stored logs.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from cranehil.commands import non_negative, summary
from cranehil.config import ConfigError
from cranehil.progress import progress as progress_bar
from cranehil.rig.recording.log_reader import LogFrames
from cranehil.runtime.clock import TICK_S
from cranehil.runtime.strict_json import emit_json

if TYPE_CHECKING:
    from cranehil.tools.resim import ResimResult


SHOWN = 10   # the signals beyond tolerance listed, worst first, without --all


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("resim", help=summary("resim"))
    p.add_argument("log", type=Path, help="a recording made by `cranehil run` or `cranehil up` (or on the rig)")
    p.add_argument("--mode", default="plant",
                   help="plant: rebuild the recorded scenario and close the loop; sensors: feed the recorded "
                        "sensor stream to the controller alone (default plant)")
    p.add_argument("--controller", action="append", default=[], metavar="KEY=VALUE",
                   help="controller keyword argument to try, e.g. kp_per_s=2.0 (repeatable)")
    p.add_argument("--tolerance", action="append", default=[], metavar="SIGNAL=ABS",
                   help="tolerance of a signal (name or Message.Signal), in the DBC's unit (repeatable)")
    p.add_argument("--steps", type=non_negative, default=1.0,
                   help="default tolerance in steps of each signal's DBC scaling (default 1)")
    p.add_argument("--crane", help="crane set for a log without a recorded scenario (sensors mode)")
    p.add_argument("--plant", metavar="CRANE", help="plant mode: build the plant from this crane file exactly (a "
                                                    "`cranehil fit` one: no spread), the valves and the controller "
                                                    "keeping the recording's data sheet")
    p.add_argument("--all", action="store_true", help="list every compared signal")
    p.add_argument("--out", type=Path, metavar="FILE",
                   help="save the re-simulated run (plant mode) as an MCAP of the same layout, its metadata naming "
                        "the recording it came from and the controller options changed")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=main)


def _tolerances(items: list[str]) -> dict[str, float]:
    """`--tolerance SIGNAL=ABS` by signal name or `Message.Signal` of the machine bus (what is compared), each a
    finite number, 0 or more."""
    from cranehil.dbc.codec import machine_codec
    codec = machine_codec()
    known = {n for m in codec.messages.values() for s in m.signals for n in (s.name, f"{m.name}.{s.name}")}
    out = {}
    for text in items:
        name, sep, value = text.partition("=")
        try:
            if not sep or not name:
                raise ValueError
            out[name] = float(value)
        except ValueError:
            raise ConfigError(f"--tolerance {text!r}: expected SIGNAL=NUMBER") from None
        if name not in known:
            raise ConfigError(f"--tolerance {text!r}: no signal {name!r} on the machine bus (a signal's name or "
                              "Message.Signal)")
        if not (math.isfinite(out[name]) and out[name] >= 0.0):
            raise ConfigError(f"--tolerance {text!r}: the tolerance must be a finite number, 0 or more")
    return out


def _check_crane(name: str | None, flag: str = "--crane"):
    """The crane `name` names (None for none), refused before the re-simulation if it does not load."""
    from cranehil.model.crane import load_crane
    if name is None:
        return None
    try:
        return load_crane(name)
    except ConfigError as exc:
        raise ConfigError(f"{flag} {name}: {exc}") from None


def _check_out(args: argparse.Namespace) -> None:
    """`--out`: plant mode only (the sensors mode has no plant to record), a file that can be written, not the
    recording itself."""
    from cranehil.commands import check_output
    if args.out is None:
        return
    from cranehil.tools.resim import MODES
    if args.mode not in MODES:
        return   # refused by the re-simulation itself, naming the modes
    if args.mode != "plant":
        raise ConfigError("--out: only the plant mode runs a whole rig to record")
    check_output("--out", args.out)
    if args.out.exists() and args.out.resolve() == args.log.resolve():
        raise ConfigError(f"--out {args.out}: that is the recording being re-simulated")


def _comparison(result: ResimResult) -> list[str]:
    """The changed options, and the metrics and bounds of the recording and the re-simulation side by side."""
    from cranehil.tools.judge import verdict_word
    lines = [f"changed: {key} {old:g} -> {new:g}" if not isinstance(old, bool) else f"changed: {key} {old} -> {new}"
             for key, (old, new) in result.changed.items()]
    if result.recorded is None:
        return [*lines, "no metrics: the sensors mode closes no loop (the plant mode does)"]
    before, after = result.recorded, result.resimulated
    lines.append(f"{'metric':34s} {'recorded':>12s} {'re-simulated':>12s} {'bound':>10s}  verdict")
    scalars = [k for k in sorted(before.metrics.keys() | after.metrics.keys())
               if all(isinstance(m.get(k, math.nan), int | float) for m in (before.metrics, after.metrics))]
    for key in scalars:   # (a steps scenario's per-step list is in --json)
        bound = "" if key not in before.bounds else f"{result.bounds[key]:10.4g}"
        verdict = "" if key not in before.bounds else \
            f"{verdict_word(before.bounds[key])} -> {verdict_word(after.bounds[key])}"
        lines.append(f"{key:34s} {before.metrics.get(key, math.nan):12.4g} {after.metrics.get(key, math.nan):12.4g} "
                     f"{bound:>10s}  {verdict}".rstrip())
    for old, new in zip(before.verdicts, after.verdicts, strict=True):
        lines.append(f"{old.expectation}: {old.measured:.4g} -> {new.measured:.4g} {new.unit}  "
                     f"{verdict_word(old.passed if old.judged else None)} -> "
                     f"{verdict_word(new.passed if new.judged else None)}")
    return lines


def main(args: argparse.Namespace) -> int:
    """Bad input (a missing or unreadable log, a bad --mode, --controller or --tolerance) raises a ValueError:
    exit 2. The re-simulation's modules (numba's among them) are imported here, so that `--help` stays fast."""
    from cranehil.tools.resim import controller_options, resimulate
    options = controller_options(args.controller)
    tolerances = _tolerances(args.tolerance)
    _check_crane(args.crane)
    plant = _check_crane(args.plant, "--plant")
    if plant is not None and args.mode != "plant":
        raise ConfigError("--plant: only the plant mode has a plant to build")
    _check_out(args)
    log = LogFrames(args.log)
    with progress_bar(round((log.end_ns - log.start_ns) * 1e-9 / TICK_S), "tick", "resim", disable=args.json) as bar:
        result = resimulate(args.log, args.mode, options, tolerances, args.steps, args.crane, progress=bar.update,
                            out=args.out, plant=plant)
    exceeded = sorted((d for d in result.signals if d.exceeded), key=lambda d: -d.max_abs / max(d.tolerance, 1e-12))
    if args.json:
        emit_json({"mode": result.mode, "duration_s": result.duration_s, "passed": result.passed,
                   "changed": {k: {"recorded": old, "new": new} for k, (old, new) in result.changed.items()},
                   "bounds": result.bounds,
                   "recorded": result.recorded and result.recorded.as_dict(),
                   "resimulated": result.resimulated and result.resimulated.as_dict(),
                   "out": args.out and str(args.out), "counts": [c.__dict__ for c in result.counts],
                   "signals": [{**d.__dict__, "exceeded": d.exceeded} for d in
                               (result.signals if args.all else exceeded)]})
        return 0 if result.passed else 1
    for line in _comparison(result):
        print(line)
    shown = result.signals if args.all else exceeded[:SHOWN]
    if shown:
        print(f"{'message':28s} {'sender':>6s} {'signal':24s} {'frames':>6s} {'max |Δ|':>10s} {'tolerance':>10s} "
              f"{'at s':>7s}")
        for d in shown:
            sender = "-" if d.source is None else f"0x{d.source:02X}"
            print(f"{d.message:28s} {sender:>6s} {d.signal:24s} {d.compared:6d} {d.max_abs:10.4g} {d.tolerance:10.4g} "
                  f"{d.at_s:7.2f}{'  !' if d.exceeded else ''}")
    if len(shown) < len(exceeded):
        print(f"... and {len(exceeded) - len(shown)} more beyond tolerance (--all lists every compared signal)")
    for c in result.counts:
        sender = "-" if c.source is None else f"0x{c.source:02X}"
        print(f"frame count differs: {c.message} from {sender}: {c.recorded} recorded, {c.resimulated} now")
    messages = {(d.message, d.source) for d in result.signals}
    print(f"{result.mode} re-simulation over {result.duration_s:.2f} s: {len(result.signals)} signals of "
          f"{len(messages)} messages compared, {len(exceeded)} beyond tolerance, {len(result.counts)} with other "
          f"frame counts: {'reproduced' if result.passed else 'DIFFERS'}")
    return 0 if result.passed else 1
