"""`cranehil param --valve JOINT ACTION`: a service tool for a valve's parameters, emulated or real, on a bus."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from cranehil.commands import summary
from cranehil.config import ConfigError
from cranehil.model.crane import JOINTS
from cranehil.runtime.replacing import replacing
from cranehil.runtime.strict_json import emit_json

if TYPE_CHECKING:
    from cranehil.tools.service_client import Result, ServiceClient

ACTIONS = ("list", "get", "set", "commit", "defaults", "export", "import")
SUCCESS = {"unlock": "Granted", "lock": "Locked"}   # every other request succeeds with "Ok"
WRITES = ("set", "commit", "defaults", "import")


def succeeded(result: Result) -> bool:
    return result.status == SUCCESS.get(result.op, "Ok")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("param", help=summary("param"),
                       description="Read or change a valve's parameters over its parameter protocol, doing the "
                                   "seed-and-key unlock for writes (and locking again after; a write that is "
                                   "refused stops the session before any commit). Prints each result in request "
                                   "order; exit 1 if any request was refused or not answered.")
    p.add_argument("action", choices=ACTIONS)
    p.add_argument("args", nargs="*", metavar="ARG", help="get: NAME...; set: NAME=VALUE...; export/import: FILE")
    p.add_argument("--valve", required=True, choices=JOINTS, help="the joint whose valve")
    p.add_argument("--bus", default="socketcan:can0", help="the machine bus (default socketcan:can0)")
    p.add_argument("--crane", default="hmf680", help="crane set that numbers the valves (bundled name or TOML)")
    p.add_argument("--timeout", type=float, default=0.5, metavar="S", help="answer time-out per request")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=main)


def _check(action: str, args: list[str], client: ServiceClient) -> dict[str, float]:
    """The arguments checked (names, numbers, the file) before anything is sent; the values to write."""
    from cranehil.tools.service_client import UnknownParameter
    if action == "get" and not args:
        raise ConfigError("get: name at least one parameter")
    if action in ("export", "import") and len(args) != 1:
        raise ConfigError(f"{action}: give one FILE")
    if action in ("commit", "defaults", "list") and args:
        raise ConfigError(f"{action} takes no arguments")
    if action == "export" and Path(args[0]).is_dir():
        raise ConfigError(f"export: {args[0]} is a folder")
    writes = _import(Path(args[0]), client.n) if action == "import" else _assignments(args) if action == "set" else {}
    for name in [*(args if action == "get" else []), *writes]:
        try:
            client.known(name)
        except UnknownParameter as exc:
            raise ConfigError(str(exc)) from None
    return writes


def _import(path: Path, valve: int) -> dict[str, float]:
    try:
        doc = json.loads(path.read_text())
        values = {str(k): float(v) for k, v in doc["parameters"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ConfigError(f"{path}: not a parameter export ({exc})") from exc
    if doc.get("valve", valve) != valve:
        raise ConfigError(f"{path}: exported from valve {doc['valve']}, not valve {valve}")
    return values


def _assignments(args: list[str]) -> dict[str, float]:
    if not args:
        raise ConfigError("set: give NAME=VALUE at least once")
    out = {}
    for arg in args:
        name, sep, raw = arg.partition("=")
        try:
            value = float(raw)
        except ValueError:
            sep = ""
        if not sep or not name:
            raise ConfigError(f"set: {arg!r} must look like NAME=VALUE (a number)")
        out[name] = value
    return out


def _session(client: ServiceClient, bus: str, timeout_s: float) -> None:
    """Run the queued requests on the bus until all are answered (or timed out)."""
    from cranehil.rig.system.buses import bus_ports
    from cranehil.runtime.runner import LocalRunner
    with bus_ports(bus, None, roles=("machine",)) as ports:
        LocalRunner([client], ports, client.period_s).run_realtime(2 * len(client.queue) * timeout_s + 1.0,
                                                                  lambda: client.idle)


def _requests(client: ServiceClient, action: str, writes: dict[str, float], bus: str, timeout_s: float) -> None:
    """Reads in one session; writes unlocked, and the commit (or restore) only once every write was taken."""
    if action not in WRITES:
        for name in client.param_ids if action in ("list", "export") else writes or []:
            client.get(name)
        _session(client, bus, timeout_s)
        return
    client.unlock()
    for name, value in writes.items():
        client.set(name, value)
    _session(client, bus, timeout_s)
    if all(succeeded(r) for r in client.results):
        if action in ("commit", "import"):
            client.commit()
        elif action == "defaults":
            client.restore_defaults()
    client.lock()
    _session(client, bus, timeout_s)


def _export(path: Path, valve: int, results: list[Result]) -> None:
    """The values read, written beside the target and renamed over it."""
    doc = {"valve": valve, "parameters": {r.name: r.value for r in results}}
    with replacing(path) as part:
        part.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")


def main(args: argparse.Namespace) -> int:
    from cranehil.dbc.codec import bus_codecs
    from cranehil.model.crane import load_crane
    from cranehil.tools.service_client import ServiceClient

    if not args.timeout > 0:
        raise ConfigError(f"--timeout {args.timeout:g}: must be above 0 s")
    number = load_crane(args.crane).joint(args.valve).valve_number
    client = ServiceClient({"machine": bus_codecs()["machine"]}, number, timeout_s=args.timeout)
    writes = _check(args.action, args.args, client)
    _requests(client, args.action, writes if args.action in WRITES else dict.fromkeys(args.args, 0.0),
              args.bus, args.timeout)
    results = client.results
    failed = [r for r in results if not succeeded(r)]
    if args.action == "export" and not failed:   # a partial export would replace a good one: none
        _export(Path(args.args[0]), number, results)
    if args.json:
        emit_json([r.__dict__ for r in results])
    else:
        for r in results:
            print(f"{r.op:8s} {r.name or '':24s} {r.status:14s} {'' if r.value is None else f'{r.value:g}'}")
    if failed:
        print(f"cranehil param: {len(failed)} request(s) refused or not answered"
              + ("; nothing committed" if args.action in ("commit", "import", "defaults") else "")
              + ("; nothing exported" if args.action == "export" else ""), file=sys.stderr)
        return 1
    return 0
