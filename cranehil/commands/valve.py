"""`cranehil valve`: run one emulated smart valve on a bus, as its own process.

Real time by default (what a real valve does); `--lockstep` makes it a
participant of a lockstep rig whose clock runs elsewhere on the rig bus.
Ctrl-C stops it cleanly.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from cranehil.commands import summary
from cranehil.model.crane import JOINTS, load_crane


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("valve", help=summary("valve"),
                       description=__doc__.split("\n")[0])
    p.add_argument("--name", required=True, choices=JOINTS, help="which joint's valve section")
    p.add_argument("--crane", default="hmf680", help="crane parameter set: bundled name or TOML path")
    p.add_argument("--bus", default="virtual", help="machine bus, e.g. socketcan:vcan0 (default: virtual)")
    p.add_argument("--rig-bus", default="virtual", help="rig I/O bus, e.g. socketcan:vcan1 (default: virtual)")
    p.add_argument("--number", type=int, help="valve number 0..15 (default: the crane file's)")
    p.add_argument("--address", type=source_address, help="J1939 source address (default: 0x80 + number)")
    p.add_argument("--store", type=Path, help="parameter file (default: ./valve-NAME.json)")
    p.add_argument("--seed", type=int, default=0, help="seed of the valve's random numbers (service seeds)")
    p.add_argument("--lockstep", action="store_true", help="take part in a lockstep rig instead of real time")
    p.add_argument("--duration", type=float, default=math.inf, help="stop after this many seconds (real time)")
    p.set_defaults(func=main)


def source_address(text: str) -> int:
    """An argparse type: a J1939 source address, 0..0xFD in decimal or 0x hex (0xFE and 0xFF are the null and
    global addresses)."""
    try:
        value = int(text, 0)
    except ValueError:
        value = -1
    if not 0 <= value <= 0xFD:
        raise argparse.ArgumentTypeError(f"{text!r} is not a J1939 source address (0..253, or 0x00..0xFD)")
    return value


def main(args: argparse.Namespace) -> int:
    from cranehil.dbc import dm1
    from cranehil.dbc.codec import bus_codecs
    from cranehil.firmware_sim.valve_node import VALVE_BASE_ADDRESS, ValveNode, ValveSettings
    from cranehil.rig.system.buses import bus_ports
    from cranehil.runtime.clock import TICK_S
    from cranehil.runtime.runner import LocalRunner, serve_lockstep
    crane = load_crane(args.crane)
    joint = crane.joint(args.name)
    number = joint.valve_number if args.number is None else args.number
    if not 0 <= number <= 15:
        raise ValueError(f"valve number {number} outside 0..15")
    if not args.duration > 0:
        raise ValueError(f"--duration {args.duration:g}: must be above 0 s (leave it out to run until stopped)")
    codecs = bus_codecs()
    settings = ValveSettings(number, VALVE_BASE_ADDRESS + number if args.address is None else args.address,
                             args.store or Path(f"valve-{args.name}.json"), args.seed)
    valve = ValveNode(joint, settings, codecs)
    if valve.service.param_fault:   # as DM1 says on the bus: the stored set is unusable, the defaults are in use
        print(f"valve {number}: {settings.store_path} is unusable ({valve.service.param_fault_reason}); running on the "
              f"factory defaults (DM1 SPN {dm1.SPN_PARAMETERS})", file=sys.stderr, flush=True)
    with bus_ports(args.bus, args.rig_bus) as ports:
        print(f"valve {number} ({args.name}) at address 0x{settings.source_address:02X} on {args.bus} / "
              f"{args.rig_bus}, parameters {settings.store_path} (version {valve.params.version})", flush=True)
        if args.lockstep:
            ticks = serve_lockstep(valve, ports, TICK_S)
            print(f"valve {number}: {ticks} lockstep ticks")
        else:
            runner = LocalRunner([valve], ports, valve.period_s)
            try:
                stats = runner.run_realtime(args.duration)
            except KeyboardInterrupt:
                print(f"valve {number}: stopped")
                return 0
            finally:
                valve.close()
            print(f"valve {number}: {stats.ticks} cycles, {stats.missed_cycles} missed, mode {valve.mode}")
    return 0
