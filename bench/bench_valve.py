"""One valve node's cost per 10 ms tick, with its traffic: a command every other tick, the rig inputs every tick.

The frames are fed straight into the valve's inbox (already encoded, as a bus
would deliver them); the valve decodes them, runs its programs, damping,
monitoring and diagnostics, and sends everything it sends on the rig. The
baseline in the same run is a bare node that only sends the spool reference
every tick: the least a valve tick has to do.
"""

import time

import can

from cranehil.dbc.codec import bus_codecs
from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.rig.system.buses import bus_ports
from cranehil.runtime.node import Node

TICKS = 20_000


def _frames(codecs, spool):
    m, r = codecs["machine"], codecs["rig"]
    avc = m.message("AuxValveCommand_1")
    commands = [can.Message(arbitration_id=m.arbitration_id(avc, 0x20), is_extended_id=True,
                            data=m.encode(avc.name, {"PortFlowCommand": 40, "ValveState": 1, "FailSafeMode": 0,
                                                     "PortFlowCommandExt": 40, "Counter": k % 16}))
                for k in range(16)]
    inputs = can.Message(arbitration_id=r.message("ValveInputs_1").frame_id, is_extended_id=False,
                         data=r.encode("ValveInputs_1", {"SpoolPosition": spool, "AnalogInput1": 2.6,
                                                         "AnalogInput2": 1.5}))
    return commands, inputs


def _run(node, commands, inputs, feed: bool) -> float:
    with bus_ports("virtual", "virtual", f"bench-{node.name}-{feed}") as ports:
        node.attach(ports)
        t0 = time.perf_counter()
        for k in range(TICKS):
            if feed:
                if k % 2 == 0:
                    node.inboxes["machine"].append(commands[(k // 2) % 16])
                node.inboxes["rig"].append(inputs)
                node.drain("machine")
                node.drain("rig")
            node.tick(k * 0.01)
        return time.perf_counter() - t0


def main() -> None:
    codecs = bus_codecs()
    crane = load_crane(CRANE_DIR / "hmf680.toml")
    valve = ValveNode(crane.joint("shoulder"), ValveSettings(1, 0x81), codecs)
    spool = valve.factory.spool_reference(40, 1)  # the plant's spool sits where the valve puts it
    valve.factory.reset()
    commands, inputs = _frames(codecs, spool)
    bare = Node("Valve1", codecs, 0x81)
    bare.every("rig", "SpoolReference_1", lambda now: {"SpoolReference": 0.25}, period_s=0.01)
    wall = _run(valve, commands, inputs, feed=True)
    base = _run(bare, commands, inputs, feed=False)
    print(f"valve node: {TICKS / wall:,.0f} ticks/s ({wall / TICKS * 1e6:.1f} us/tick; goal >= 20,000 ticks/s), "
          f"mode {valve.mode}, spool ref {valve.spool_reference:.3f}")
    print(f"baseline, bare node sending the spool reference: {TICKS / base:,.0f} ticks/s "
          f"({base / TICKS * 1e6:.1f} us/tick); valve / baseline cost: {wall / base:.1f}x")
