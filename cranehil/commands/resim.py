"""`cranehil resim LOG.mcap`: re-run a recording with the current controller (and plant) and diff the outputs.

Prints the signals whose difference exceeds their tolerance (worst first,
relative to the tolerance), the messages whose frame counts differ, and a
summary; `--all` lists every compared signal. Exit status 0 when the
re-simulation reproduces the recording within the tolerances, 1 when it does
not: the check a regression test runs on stored logs.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from tqdm import tqdm

from cranehil.commands import non_negative, summary
from cranehil.config import ConfigError
from cranehil.rig.recording.log_reader import LogFrames
from cranehil.runtime.clock import TICK_S
from cranehil.runtime.strict_json import emit_json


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
    p.add_argument("--all", action="store_true", help="list every compared signal")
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


def _check_crane(name: str | None) -> None:
    """Refuse a `--crane` that does not load, before the re-simulation (which needs it only without a scenario)."""
    from cranehil.model.crane import load_crane
    if name is not None:
        try:
            load_crane(name)
        except ConfigError as exc:
            raise ConfigError(f"--crane {name}: {exc}") from None


def main(args: argparse.Namespace) -> int:
    """Bad input (a missing or unreadable log, a bad --mode, --controller or --tolerance) raises a ValueError:
    exit 2. The re-simulation's modules (numba's among them) are imported here, so that `--help` stays fast."""
    from cranehil.tools.resim import controller_options, resimulate
    options = controller_options(args.controller)
    tolerances = _tolerances(args.tolerance)
    _check_crane(args.crane)
    log = LogFrames(args.log)
    with tqdm(total=round((log.end_ns - log.start_ns) * 1e-9 / TICK_S), unit="tick", disable=args.json,
              leave=False) as bar:
        result = resimulate(args.log, args.mode, options, tolerances, args.steps, args.crane, progress=bar.update)
    exceeded = sorted((d for d in result.signals if d.exceeded), key=lambda d: -d.max_abs / max(d.tolerance, 1e-12))
    if args.json:
        emit_json({"mode": result.mode, "duration_s": result.duration_s, "passed": result.passed,
                   "counts": [c.__dict__ for c in result.counts],
                   "signals": [{**d.__dict__, "exceeded": d.exceeded} for d in
                               (result.signals if args.all else exceeded)]})
        return 0 if result.passed else 1
    shown = result.signals if args.all else exceeded
    if shown:
        print(f"{'message':28s} {'sender':>6s} {'signal':24s} {'frames':>6s} {'max |Δ|':>10s} {'tolerance':>10s} "
              f"{'at s':>7s}")
        for d in shown:
            sender = "-" if d.source is None else f"0x{d.source:02X}"
            print(f"{d.message:28s} {sender:>6s} {d.signal:24s} {d.compared:6d} {d.max_abs:10.4g} {d.tolerance:10.4g} "
                  f"{d.at_s:7.2f}{'  !' if d.exceeded else ''}")
    for c in result.counts:
        sender = "-" if c.source is None else f"0x{c.source:02X}"
        print(f"frame count differs: {c.message} from {sender}: {c.recorded} recorded, {c.resimulated} now")
    messages = {(d.message, d.source) for d in result.signals}
    print(f"{result.mode} re-simulation over {result.duration_s:.2f} s: {len(result.signals)} signals of "
          f"{len(messages)} messages compared, {len(exceeded)} beyond tolerance, {len(result.counts)} with other "
          f"frame counts: {'reproduced' if result.passed else 'DIFFERS'}")
    return 0 if result.passed else 1
