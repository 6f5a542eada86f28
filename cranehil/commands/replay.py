"""`cranehil replay LOG.mcap --bus …`: the recorded frames back on the bus with their original timing."""

from __future__ import annotations

import argparse
from pathlib import Path

from cranehil.commands import count, positive, summary
from cranehil.rig.recording.log_reader import LogFrames
from cranehil.runtime.busspec import open_bus, parse_bus_spec
from cranehil.tools.replay import replay

from .export import add_filters, check_start, selection


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help=summary("replay"))
    p.add_argument("log", type=Path, metavar="LOG.mcap")
    p.add_argument("--to-bus", dest="machine_bus", default="virtual", metavar="SPEC",
                   help="where the machine bus's frames go (default: virtual)")
    p.add_argument("--to-rig-bus", dest="rig_bus", metavar="SPEC", help="where the rig bus's frames go (default: "
                   "not replayed unless --bus rig is given, then the machine bus's target)")
    p.add_argument("--speed", type=positive, default=1.0, help="time factor: 2 = twice as fast")
    p.add_argument("--loop", type=count, default=1, metavar="N", help="passes; 0 = until Ctrl-C")
    add_filters(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    sel = selection(args)
    if sel.buses is None:
        sel.buses = {"machine", "rig"} if args.rig_bus else {"machine"}
    frames = LogFrames(args.log, sel)
    check_start(frames)
    targets = {"machine": args.machine_bus, "rig": args.rig_bus or args.machine_bus}
    buses = {name: open_bus(parse_bus_spec(targets[name])) for name in sel.buses}
    try:
        stats = replay(lambda: iter(frames), lambda msg: buses[msg.channel].send(msg), speed=args.speed,
                       loops=args.loop)
    except KeyboardInterrupt:
        print("replay interrupted")
        return 130
    finally:
        for bus in buses.values():
            bus.shutdown()
    p50, p99 = (stats.lateness_quantile_s(q) * 1e3 for q in (0.5, 0.99))
    print(f"{args.log}: {stats.frames} frames replayed in {stats.passes} pass(es), lateness p50 {p50:.2f} ms, "
          f"p99 {p99:.2f} ms, worst {stats.max_lateness_s * 1e3:.2f} ms")
    return 0
