"""`cranehil param --valve JOINT ACTION`: a service tool for a valve's parameters, emulated or real, on a bus."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from cranehil.commands import summary
from cranehil.runtime.config import ConfigError

ACTIONS = ("list", "get", "set", "commit", "defaults", "export", "import")
GOOD = ("Ok", "Granted", "Locked")   # every other status is a refused or unanswered request


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("param", help=summary("param"),
                       description="Read or change a valve's parameters over its parameter protocol, doing the "
                                   "seed-and-key unlock for writes (and locking again after). Prints each result "
                                   "in request order; exit 1 if any request was refused or not answered.")
    p.add_argument("action", choices=ACTIONS)
    p.add_argument("args", nargs="*", metavar="ARG", help="get: NAME...; set: NAME=VALUE...; export/import: FILE")
    p.add_argument("--valve", required=True, metavar="JOINT", help="slew, shoulder, elbow or extension")
    p.add_argument("--bus", default="socketcan:can0", help="the machine bus (default socketcan:can0)")
    p.add_argument("--crane", default="hmf680", help="crane set that numbers the valves (bundled name or TOML)")
    p.add_argument("--timeout", type=float, default=0.5, metavar="S", help="answer time-out per request")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=main)


def _queue(client, action: str, args: list[str]) -> None:
    """The requests of `action`, checked (names, numbers, files) before any is sent."""
    if action in ("list", "export"):
        names = list(client.param_ids)
    elif action == "get":
        names = args
    else:
        names = []
    if action == "get" and not args:
        raise ConfigError("get: name at least one parameter")
    if action in ("export", "import") and len(args) != 1:
        raise ConfigError(f"{action}: give one FILE")
    if action in ("commit", "defaults", "list") and args:
        raise ConfigError(f"{action} takes no arguments")
    writes = _writes(action, args)
    for name in [*names, *writes]:
        client.known(name)
    if action in ("list", "get", "export"):
        for name in names:
            client.get(name)
        return
    client.unlock()
    for name, value in writes.items():
        client.set(name, value)
    if action in ("commit", "import"):
        client.commit()
    elif action == "defaults":
        client.restore_defaults()
    client.lock()


def _writes(action: str, args: list[str]) -> dict[str, float]:
    if action == "import":
        path = Path(args[0])
        try:
            doc = json.loads(path.read_text())
            return {str(k): float(v) for k, v in doc["parameters"].items()}
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise ConfigError(f"{path}: not a parameter export ({exc})") from exc
    if action != "set":
        return {}
    if not args:
        raise ConfigError("set: give NAME=VALUE at least once")
    out = {}
    for arg in args:
        name, sep, raw = arg.partition("=")
        try:
            out[name] = float(raw)
        except ValueError:
            sep = ""
        if not sep or not name:
            raise ConfigError(f"set: {arg!r} must look like NAME=VALUE (a number)")
    return out


def _export(path: Path, valve: int, results) -> None:
    """The values read, beside the target and renamed over it."""
    doc = {"valve": valve, "parameters": {r.name: r.value for r in results if r.status == "Ok"}}
    tmp = path.with_name(f".{path.name}.part")
    tmp.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)


def main(args: argparse.Namespace) -> int:
    from cranehil.dbc.codec import bus_codecs
    from cranehil.model.crane import load_crane
    from cranehil.rig.system.buses import bus_ports
    from cranehil.runtime.runner import LocalRunner
    from cranehil.tools.service_client import ServiceClient, UnknownParameter

    number = load_crane(args.crane).joint(args.valve).valve_number
    codecs = bus_codecs()
    client = ServiceClient({"machine": codecs["machine"]}, number, timeout_s=args.timeout)
    try:
        _queue(client, args.action, args.args)
    except UnknownParameter as exc:
        raise ConfigError(str(exc)) from None
    if args.action == "export" and Path(args.args[0]).is_dir():
        raise ConfigError(f"export: {args.args[0]} is a folder")
    expected = len(client.queue)   # a result each (an unlock takes two exchanges)
    with bus_ports(args.bus, None, roles=("machine",)) as ports:
        LocalRunner([client], ports, client.period_s).run_realtime(2 * expected * args.timeout + 1.0,
                                                                  lambda: client.idle)
    results = client.results
    if args.action == "export":
        _export(Path(args.args[0]), number, results)
    if args.json:
        print(json.dumps([r.__dict__ for r in results]))
    else:
        for r in results:
            print(f"{r.op:8s} {r.name or '':24s} {r.status:14s} {'' if r.value is None else f'{r.value:g}'}")
    refused = [r for r in results if r.status not in GOOD]
    if len(results) < expected or refused:
        print(f"cranehil param: {len(refused)} request(s) refused or not answered", file=sys.stderr)
        return 1
    return 0
