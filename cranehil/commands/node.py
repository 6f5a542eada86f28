"""`cranehil node NAME SCENARIO`: one rig node in this process (what `cranehil up` starts, one per node)."""

from __future__ import annotations

import argparse
from pathlib import Path

from cranehil.commands import summary
from cranehil.rig.system.node_names import NODE_NAMES


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("node", help=summary("node"))
    p.add_argument("name", choices=NODE_NAMES)
    p.add_argument("scenario", metavar="SCENARIO")
    p.add_argument("--bus", required=True, help="machine bus, e.g. socketcan:vcan0")
    p.add_argument("--rig-bus", required=True, help="rig I/O bus, e.g. socketcan:vcan1")
    p.add_argument("--out", type=Path, required=True, help="the recording (used by the Recorder)")
    p.add_argument("--realtime", action="store_true", help="run on the wall clock instead of in lockstep")
    p.add_argument("--tick-timeout", type=float, default=60.0, help="seconds to wait for the next tick")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from cranehil.rig.scenario import load_scenario
    from cranehil.rig.system.node_process import serve_node
    scenario = load_scenario(args.scenario, args.overrides)
    ticks = serve_node(args.name, scenario, args.bus, args.rig_bus, args.out, realtime=args.realtime,
                       tick_timeout_s=args.tick_timeout)
    return 0 if ticks >= 0 else 1
