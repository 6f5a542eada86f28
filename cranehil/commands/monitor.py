"""`cranehil monitor --bus …`: a live view of a bus, decoded with the DBC, refreshed in the terminal."""

from __future__ import annotations

import argparse
import sys
import time

from cranehil.commands import positive, summary
from cranehil.dbc.codec import machine_codec, rig_codec
from cranehil.runtime.busspec import open_bus, parse_bus_spec
from cranehil.tools.bus_monitor import BusMonitor

CLEAR = "\x1b[H\x1b[2J"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("monitor", help=summary("monitor"))
    p.add_argument("--bus", required=True, help="e.g. socketcan:vcan0, socketcan:can0, slcan:/dev/ttyACM0@250000")
    p.add_argument("--dbc", choices=("machine", "rig"), default="machine", help="which protocol the bus carries")
    p.add_argument("--refresh", type=positive, default=0.5, help="seconds between screens")
    p.add_argument("--duration", type=positive, help="stop after this many seconds and print one last screen")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    codec = machine_codec() if args.dbc == "machine" else rig_codec()
    monitor = BusMonitor(codec)
    bus = open_bus(parse_bus_spec(args.bus), codec.bitrate)
    live = sys.stdout.isatty() and args.duration is None
    start = time.monotonic()
    next_screen = start
    try:
        while args.duration is None or time.monotonic() - start < args.duration:
            msg = bus.recv(0.05)
            if msg is not None:
                monitor.feed(msg)
            if live and time.monotonic() >= next_screen:
                sys.stdout.write(CLEAR + monitor.render() + "\n")
                sys.stdout.flush()
                next_screen += args.refresh
    except KeyboardInterrupt:
        pass
    finally:
        bus.shutdown()
    print(monitor.render())
    return 0
