"""`cranehil judge LOG [SCENARIO]`: a recording judged after the fact against a scenario's bounds and
expectations.

The scenario is the one the recording carries (a rig run's MCAP), or SCENARIO
(a bundled name or a TOML file) for any other log or to judge by another. A run
made on the rig with a real ECU is judged later by the same code as a run in
one process; a log without the rig's truth channels (a real crane's: BLF, ASC,
candump or an MCAP of the machine bus) is judged on what it has, every check
that needs the truth reported as not judged. Exit 0 when every judged check
passed (and at least one was judged), 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cranehil.commands import summary
from cranehil.config import ConfigError
from cranehil.runtime.strict_json import emit_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("judge", help=summary("judge"), description=__doc__.split("\n\n")[1])
    p.add_argument("log", type=Path, metavar="LOG", help="a recording (.mcap) or a log python-can reads")
    p.add_argument("scenario", nargs="?", metavar="SCENARIO", help="judge by this scenario instead of the recorded")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of SCENARIO (repeatable)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from cranehil.rig.scenario import load_scenario
    from cranehil.tools.judge import describe, judge_recording
    from cranehil.tools.recorded_run import recorded_scenario
    if not args.log.is_file():
        raise ConfigError(f"{args.log}: no such file")
    if args.overrides and args.scenario is None:
        raise ConfigError("--set: give the SCENARIO whose keys it overrides")
    if args.scenario is not None:
        scenario = load_scenario(args.scenario, args.overrides)
    else:
        scenario = recorded_scenario(args.log) if args.log.suffix.lower() == ".mcap" else None
        if scenario is None:
            raise ConfigError(f"{args.log}: carries no scenario; name the SCENARIO to judge it by")
    checks = len(scenario.bounds) + len(scenario.expectations)
    if not checks:
        raise ConfigError(f"{scenario.source}: no [bounds] and no [[expect]]: nothing to judge by")
    judgement = judge_recording(args.log, scenario)
    ok = not judgement.failed and len(judgement.not_judged) < checks
    if args.json:
        emit_json({"log": str(args.log), "scenario": scenario.name, **judgement.as_dict()})
        return 0 if ok else 1
    print(f"{args.log}: judged by scenario {scenario.name} over {judgement.ticks} ticks"
          + ("" if judgement.truth else " (no truth channels: the machine bus only)"))
    print("\n".join(describe(judgement)))
    if judgement.failed:
        print(f"failed: {', '.join(judgement.failed)}")
    elif not ok:
        print("cranehil judge: nothing judged: every check needs the truth this log does not have", file=sys.stderr)
    return 0 if ok else 1
