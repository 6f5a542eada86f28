"""`cranehil run SCENARIO`: run a scenario in one process and print its metrics and the MCAP path."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cranehil.commands import check_output, summary
from cranehil.rig.operator.bundled import bundled_scenarios
from cranehil.runtime.strict_json import emit_json

JOIN_TIMEOUT_S = 10.0   # how long a run waits for a joined node's acknowledgement of a tick, s


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help=summary("run"),
                       description="Run a scenario in one process. SCENARIO is a bundled name "
                                   f"({', '.join(bundled_scenarios())}) or a path to a TOML file.")
    p.add_argument("scenario", metavar="SCENARIO")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--out", type=Path, help="MCAP file to write (default out/<scenario>-seed<N>.mcap)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--realtime", action="store_true", help="pace the run by the wall clock")
    p.add_argument("--bus", default="virtual", help="machine bus (default: virtual)")
    p.add_argument("--rig-bus", default="virtual", help="rig I/O bus (default: virtual)")
    p.add_argument("--join", metavar="NODES",
                   help="leave these nodes (e.g. Controller) to another program on the buses, which takes part in "
                        "lockstep (dbc/INTERFACE.md)")
    p.add_argument("--join-timeout", type=float, default=JOIN_TIMEOUT_S,
                   help="seconds the rig waits for a joined node's acknowledgement of a tick (default 10)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set load_kg=200 (repeatable)")
    p.set_defaults(func=main)


def _joined(args: argparse.Namespace) -> tuple[str, ...]:
    """The nodes --join leaves to another program: on buses it can reach (a named virtual channel is another
    thread's; the bare embedded bus nobody else's)."""
    from cranehil.rig.system.node_names import joined_nodes
    if args.join is None:
        if args.join_timeout != JOIN_TIMEOUT_S:
            raise ValueError("--join-timeout: only with --join")
        return ()
    join = joined_nodes(args.join, in_process=True, realtime=args.realtime)
    if "virtual" in (args.bus, args.rig_bus):
        raise ValueError("--join: give --bus and --rig-bus that the joined program is on (socketcan:vcan0, ...); "
                         "nothing else reaches the embedded bus")
    if not args.join_timeout > 0:
        raise ValueError(f"--join-timeout {args.join_timeout:g}: must be above 0 s")
    return join


def main(args: argparse.Namespace) -> int:
    from cranehil.rig.recording.run_file import default_out, partial_path
    from cranehil.rig.scenario import load_scenario
    from cranehil.rig.system.assembly import RunOptions, run_scenario
    overrides = list(args.overrides)
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    scenario = load_scenario(args.scenario, overrides)
    join = _joined(args)
    out = args.out or default_out(scenario)
    check_output("--out", out)   # before the run, not after it
    options = RunOptions(args.bus, args.rig_bus, args.out, args.realtime, join=join,
                         join_timeout_s=args.join_timeout)
    try:
        result = run_scenario(scenario, options)
    except KeyboardInterrupt:
        part = partial_path(out)
        if part.exists():
            print(f"cranehil run: the recording so far is in {part} (`cranehil recover` makes a cut one whole)",
                  file=sys.stderr)
        raise
    passed = all(result["passed"].values())
    if not result["passed"]:   # as `cranehil test` fails such a file (the exit status stays the run's)
        print(f"cranehil run: warning: {scenario.source} has no bounds and no expectations: nothing checked",
              file=sys.stderr)
    if args.json:
        emit_json(result)
        return 0 if passed else 1
    from cranehil.rig.system.run_report import report
    for line in report(scenario, result):
        print(line)
    print(f"mcap: {result['mcap']}")
    return 0 if passed else 1
