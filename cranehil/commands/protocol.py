"""`cranehil protocol`: the bus-load figure and the generated protocol reference."""

from __future__ import annotations

import argparse
import sys

from cranehil.commands import summary
from cranehil.dbc.busload import bus_load, format_report
from cranehil.dbc.codec import machine_codec, rig_codec
from cranehil.dbc.reference import REFERENCE_PATH, render_reference


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("protocol", help=summary("protocol"))
    verbs = p.add_subparsers(dest="verb", metavar="VERB", required=True)
    load = verbs.add_parser("busload", help="worst-case bus load of the cyclic traffic")
    load.set_defaults(func=busload)
    doc = verbs.add_parser("doc", help="write (or --check) dbc/PROTOCOL.md from the DBC files")
    doc.add_argument("--check", action="store_true", help="fail if the reference is out of date")
    doc.set_defaults(func=reference)


def busload(args: argparse.Namespace) -> int:
    for codec in (machine_codec(), rig_codec()):
        print(format_report(bus_load(codec)))
    return 0


def reference(args: argparse.Namespace) -> int:
    text = render_reference(machine_codec(), rig_codec())
    if args.check:
        if not REFERENCE_PATH.exists() or REFERENCE_PATH.read_text() != text:
            print(f"{REFERENCE_PATH} is out of date: run `cranehil protocol doc`", file=sys.stderr)
            return 1
        print(f"{REFERENCE_PATH} is up to date")
        return 0
    REFERENCE_PATH.write_text(text)
    print(f"wrote {REFERENCE_PATH}")
    return 0
