"""One rig node in a process of its own: build the scenario's nodes, keep the one asked for, serve it.

The node opens its own connections to both buses and then either takes part
in the lockstep that the supervisor (`cranehil up`) drives over the rig bus,
or runs on the wall clock (`realtime`, for a rig with real hardware, which
cannot take part in lockstep). It prints `ready NAME` once its buses are open,
and the operator prints its metrics as one JSON line when the run ends.
SIGTERM (which the `cranehil` command turns into Ctrl-C) ends the run: the node closes, the recorder
finishes its file.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cranehil.dbc.codec import bus_codecs
from cranehil.rig.operator.operator_node import OperatorNode
from cranehil.rig.recording.run_file import settle_recording
from cranehil.rig.scenario import Scenario
from cranehil.runtime.clock import TICK_S
from cranehil.runtime.runner import LocalRunner, serve_lockstep

from .assembly import build_nodes
from .buses import bus_ports
from .node_names import NODE_NAMES


def serve_node(name: str, scenario: Scenario, machine_bus: str, rig_bus: str, out: Path, *, realtime: bool = False,
               tick_timeout_s: float = 60.0) -> int:
    """Serve node `name` until the run ends; returns the ticks served."""
    if name not in NODE_NAMES:
        raise ValueError(f"no rig node named {name!r} (nodes: {', '.join(NODE_NAMES)})")
    codecs = bus_codecs()
    nodes, operator, recorder = build_nodes(scenario, codecs, out, realtime, record=name == "Recorder")
    node = next(n for n in nodes if n.name == name)
    for other in nodes:
        if other is not node:
            other.close()
    finished = False
    try:
        with bus_ports(machine_bus, rig_bus) as ports:
            print(f"ready {name}", flush=True)
            if realtime:
                until = (lambda: operator.done) if node is operator else None
                ticks = LocalRunner([node], ports, TICK_S).run_realtime(scenario.duration_s, until).ticks
            else:
                ticks = serve_lockstep(node, ports, TICK_S, tick_timeout_s)
            finished = True
    except KeyboardInterrupt:
        ticks = 0
    finally:
        node.close()   # once: a second close is a no-op
        if recorder is not None:
            settle_recording(out, recorder, finished)
    if isinstance(node, OperatorNode):
        print(json.dumps({"metrics": node.metrics()}), flush=True)
    if recorder is not None and recorder.error is not None:
        print(f"Recorder: {recorder.error}", file=sys.stderr)
        return -1
    return ticks
