"""A valve with a service client on a private bus, run in lockstep: the wiring the valve tests share."""

from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from cranehil.tools.service_client import ServiceClient
from tests.runtime.helpers import CODECS, private_ports

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
VALVE = 1


def make_valve(store=None, seed=0, joint="shoulder", number=VALVE):
    return ValveNode(CRANE.joint(joint), ValveSettings(number, 0x80 + number, store_path=store, seed=seed), CODECS)


def run_service(valve, script, *extra_nodes, max_s=5.0):
    """Run `script(client)`'s queued operations against `valve`; return the client's results."""
    client = ServiceClient(CODECS, valve.settings.number)
    script(client)
    runner = LocalRunner([client, valve, *extra_nodes], private_ports(), 0.01, clock_node=Node("RigClock", CODECS))
    runner.run_lockstep(max_s, lambda: client.idle)
    return client.results
