"""Putting a scenario's faults where they happen: each node's transceiver, the plant's sensors and physics.

`install_faults` gives every node whose traffic a fault touches a `FrameGate`,
the plant node its `SignalFaults` (as its value filter) and `PlantFaults`,
and returns the nodes a fault adds to the run (a babbler). The operator reads
its own faults (dead-man released) from the scenario. Built the same way in
one process and in one process per node, so a fault acts alike in both.
"""

from __future__ import annotations

from cranehil.dbc.codec import Codec
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.runtime.node import Node

from .babbler import BabblerNode
from .frame_gate import FRAME_KINDS, FrameGate, applies
from .plant_faults import PLANT_KINDS, PlantFaults
from .signals import SIGNAL_KINDS, SignalFaults
from .spec import Fault


def faults_on(faults: tuple[Fault, ...], names: tuple[str, ...], crane: CraneSpec,
              codecs: dict[str, Codec]) -> list[Fault]:
    """The faults that would act in a node named in `names`: in its transceiver (on the node, or on a message it
    sends: the DBC's senders), in the plant's sensors and physics for the plant, and a babbler beside any of
    them (it takes a node's address, which a node joined from outside keeps)."""
    valves = {j: f"Valve{crane.joint(j).valve_number}" for j in JOINTS}

    def sends(name: str, message: str) -> bool:
        return any(message in c.messages and name in c.message(message).senders for c in codecs.values())

    def on(fault: Fault, name: str) -> bool:
        if fault.kind in FRAME_KINDS:
            return fault.target == name or sends(name, fault.target)
        if fault.kind in (*SIGNAL_KINDS, *PLANT_KINDS):
            return name == "Plant"
        return fault.kind == "babbling" or applies(fault, name, valves)
    return [f for f in faults if names and any(on(f, name) for name in names)]


def install_faults(nodes: list[Node], faults: tuple[Fault, ...], crane: CraneSpec, codecs: dict[str, Codec],
                   seed: int) -> list[Node]:
    """Install `faults` on `nodes` (in place); the extra nodes the faults need."""
    if not faults:
        return []
    valves = {j: f"Valve{crane.joint(j).valve_number}" for j in JOINTS}
    addresses = codecs["machine"].node_addresses
    for node in nodes:
        mine = [f for f in faults if applies(f, node.name, valves)]
        if mine:
            node.transceiver = FrameGate(mine, codecs, seed, addresses)
        if node.name == "Plant":
            signals, physical = SignalFaults(list(faults), codecs, seed), PlantFaults(list(faults))
            if signals:
                node.value_filter = signals.apply
            if physical:
                node.faults = physical
    babbling = [f for f in faults if f.kind == "babbling"]
    return [BabblerNode(babbling, codecs)] if babbling else []
