"""`cranehil up SCENARIO --bus … --rig-bus …`: the rig with one process per node, supervised.

Every emulated node (by default all of them: plant, the four valves,
controller, operator, recorder) runs as `cranehil node NAME` in its own
process on the given buses. In lockstep (the default, for vcan0 and CI) this
process is the rig clock: it ticks the nodes as fast as they go, so the
recording is the same as `cranehil run`'s. With real hardware on the bus
(`--emulate` leaves those nodes out), real valves or a real controller cannot
take part in lockstep: run `--realtime`, every node on the wall clock. A
program that answers the rig clock's ticks (`--join Controller`: a controller
cranehil did not write, dbc/INTERFACE.md) takes part in lockstep like an
emulated node. The bounds and [[expect]] are judged from the recording, by
the code that judges a run in one process (`cranehil judge`). A node
that dies is reported by name with its exit status and the run stops cleanly;
Ctrl-C (or SIGTERM) stops every node and lets the recorder finish its file.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from cranehil.commands import check_output, summary
from cranehil.config import ConfigError
from cranehil.rig.system.buses import bus_ports
from cranehil.rig.system.node_names import NODE_NAMES, joined_nodes
from cranehil.rig.system.supervisor import NodeDied, Supervisor
from cranehil.runtime.strict_json import emit_json

if TYPE_CHECKING:
    from cranehil.rig.scenario import Scenario

GROUPS = {"plant": ["Plant"], "valves": ["Valve0", "Valve1", "Valve2", "Valve3"], "controller": ["Controller"],
          "operator": ["Operator"], "recorder": ["Recorder"]}


def emulated_nodes(spec: str) -> list[str]:
    """Node names from a comma-separated list of groups (plant, valves, controller, operator, recorder) or names."""
    names: list[str] = []
    for item in (s.strip() for s in spec.split(",") if s.strip()):
        found = GROUPS.get(item.lower()) or ([item] if item in NODE_NAMES else None)
        if found is None:
            raise ValueError(f"--emulate: unknown node {item!r} (groups: {', '.join(GROUPS)}; "
                             f"nodes: {', '.join(NODE_NAMES)})")
        names += [n for n in found if n not in names]
    return [n for n in NODE_NAMES if n in names]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("up", help=summary("up"),
                       description=__doc__.split("\n\n")[1])
    p.add_argument("scenario", metavar="SCENARIO")
    p.add_argument("--bus", required=True,
                   help="machine bus: socketcan:vcan0, socketcan:can0, slcan:/dev/ttyACM0@250000")
    p.add_argument("--rig-bus", required=True, help="rig I/O bus, e.g. socketcan:vcan1")
    p.add_argument("--emulate", default=",".join(GROUPS),
                   help="nodes to emulate: groups plant, valves, controller, operator, recorder or node names "
                        "(default: all)")
    p.add_argument("--join", metavar="NODES",
                   help="nodes another program is (e.g. Controller: one not written by cranehil), which takes part "
                        "in lockstep: the rig clock waits for its TickAck (dbc/INTERFACE.md)")
    p.add_argument("--realtime", action="store_true", help="every node on the wall clock (needed with hardware)")
    p.add_argument("--out", type=Path, help="MCAP file (default out/<scenario>-seed<N>.mcap)")
    p.add_argument("--ready-timeout", type=float, default=120.0, help="seconds for the node processes to start")
    p.add_argument("--tick-timeout", type=float, default=30.0, help="seconds a node may take for one tick")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.set_defaults(func=main)



def _refuse_unjudgeable(scenario: Scenario, names: list[str]) -> None:
    """Refuse what a rig of processes cannot do: a babbling node (only in one process), and [[expect]] without the
    recorder, from whose recording they are judged."""
    if any(f.kind == "babbling" for f in scenario.faults):
        raise ConfigError(f"{scenario.source}: a 'babbling' fault needs the babbler node, which runs only in one "
                          "process (cranehil run, cranehil test)")
    if scenario.expectations and "Recorder" not in names:
        raise ConfigError(f"{scenario.source}: [[expect]] are judged from the recording: emulate the recorder "
                          "(or add --set expect=[])")


def main(args: argparse.Namespace) -> int:
    from cranehil.rig.recording.run_file import default_out, partial_path, refuse_over_partial
    from cranehil.rig.scenario import load_scenario
    scenario = load_scenario(args.scenario, args.overrides)
    names = _layout(args, scenario)
    with bus_ports(args.bus, args.rig_bus):   # a bus that does not open is said once, before any node starts
        pass
    out = args.out or default_out(scenario)
    check_output("--out", out)
    refuse_over_partial(out)
    out.parent.mkdir(parents=True, exist_ok=True)

    def argv(name: str) -> list[str]:
        cmd = [sys.executable, "-m", "cranehil", "node", name, args.scenario, "--bus", args.bus,
               "--rig-bus", args.rig_bus, "--out", str(out), "--tick-timeout", str(args.tick_timeout)]
        cmd += [a for o in args.overrides for a in ("--set", o)]
        return cmd + (["--realtime"] if args.realtime else [])

    supervisor = Supervisor(argv, names)
    status = 1
    try:
        supervisor.wait_ready(args.ready_timeout)
        for child in supervisor.children.values():
            print(f"started {child.name} (pid {child.proc.pid})", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        if args.realtime:
            _run_realtime(supervisor, scenario.duration_s)
            sim_s = scenario.duration_s
        else:
            sim_s = _run_lockstep(supervisor, names, args, scenario.duration_s)
        statuses = supervisor.wait(args.tick_timeout + 30.0)
        bad = {n: s for n, s in statuses.items() if s != 0}
        if bad:
            name, code = next(iter(bad.items()))
            raise NodeDied(name, code if code is not None else 0)
        status = 0
    except NodeDied as exc:
        print(f"cranehil up: {exc}; stopping the rig (the recording so far stays in {partial_path(out)})",
              file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("cranehil up: interrupted; stopping every node", file=sys.stderr)
        return 130
    finally:
        if status != 0:   # stopped by a death, an interrupt or an error: end every node, the recorder last
            supervisor.stop()
    return _report(args, scenario, supervisor, out, names, sim_s, time.perf_counter() - t0)


def _layout(args: argparse.Namespace, scenario: Scenario) -> list[str]:
    """The nodes to start as processes; what another program is (`--join`, into `args.join`) and what cannot run
    this way refused first."""
    from cranehil.dbc.codec import bus_codecs
    from cranehil.rig.system.assembly import refuse_faults_on_joined
    args.join = joined_nodes(args.join, realtime=args.realtime) if args.join is not None else ()
    names = [n for n in emulated_nodes(args.emulate) if n not in args.join]
    _refuse_unjudgeable(scenario, names)
    refuse_faults_on_joined(scenario, args.join, bus_codecs())
    missing = [n for n in NODE_NAMES if n not in names and n not in args.join]
    if not args.realtime and missing:
        raise ValueError(f"lockstep needs every node emulated or joined ({', '.join(missing)} would be real "
                         "hardware on its own clock): add --realtime, or --join a node that answers the ticks")
    return names


def _report(args: argparse.Namespace, scenario: Scenario, supervisor: Supervisor, out: Path, names: list[str],
            sim_s: float, wall_s: float) -> int:
    """Print the run's verdicts (as JSON with --json); 0 when every one passed, else 1."""
    judged = _judged(scenario, supervisor, out, "Recorder" in names)
    lines = judged.pop("lines")
    result = {"scenario": scenario.name, "seed": scenario.seed, "processes": len(names),
              "joined": list(args.join), "sim_time_s": sim_s, "wall_time_s": wall_s, **judged, "mcap": str(out)}
    if args.json:
        emit_json(result)
    else:
        print(f"scenario {scenario.name}: {sim_s:.2f} s simulated in {wall_s:.2f} s "
              f"({sim_s / max(wall_s, 1e-9):.2f}x) by {len(names)} processes"
              + (f" and {', '.join(args.join)} from outside" if args.join else ""))
        print("\n".join(lines))
        print(f"mcap: {out}")
    return 0 if all(judged["passed"].values()) else 1


def _judged(scenario: Scenario, supervisor: Supervisor, out: Path, recorded: bool) -> dict:
    """The run's metrics and verdicts: judged from its recording (the same code and frames as a run in one
    process), or without a recorder from the operator's own metrics (no [[expect]]: refused before)."""
    from cranehil.rig.faults.verdicts import bound_verdicts
    from cranehil.tools.judge import Judgement, describe, judge_recording
    if recorded:
        judgement = judge_recording(out, scenario)
    else:
        metrics = (supervisor.result("Operator") or {}).get("metrics", {})
        judgement = Judgement(metrics, bound_verdicts(scenario.bounds, metrics), [], truth=True, ticks=0)
    return {**judgement.as_dict(), "lines": describe(judgement)}


def _run_lockstep(supervisor: Supervisor, names: list[str], args: argparse.Namespace, duration_s: float) -> float:
    from cranehil.dbc.codec import bus_codecs
    from cranehil.runtime.clock import TICK_S
    from cranehil.runtime.lockstep import LockstepTimeout
    from cranehil.runtime.node import Node
    from cranehil.runtime.runner import LocalRunner
    codecs = bus_codecs()
    with bus_ports(args.bus, args.rig_bus) as ports:
        runner = LocalRunner([], ports, TICK_S, clock_node=Node("RigClock", codecs),
                             remote_participants=(*names, *args.join), ack_timeout_s=args.tick_timeout,
                             watch=supervisor.check, joined=args.join)
        try:
            return runner.run_lockstep(duration_s).sim_time_s
        except LockstepTimeout:
            time.sleep(0.5)
            supervisor.check()   # a silent node is usually a dead one: name it with its status
            raise


def _run_realtime(supervisor: Supervisor, duration_s: float) -> None:
    deadline = time.monotonic() + duration_s + 10.0
    while time.monotonic() < deadline:
        supervisor.check()
        if all(c.proc.poll() is not None for c in supervisor.children.values()):
            return
        time.sleep(0.1)
