"""Every fault kind has exactly one place that makes it happen, and installing puts each on the node it belongs
to: the transceiver of the node it touches, the plant's sensors and physics, a babbler for a babbling node."""

from cranehil.dbc.codec import bus_codecs
from cranehil.rig.faults.babbler import BabblerNode
from cranehil.rig.faults.frame_gate import GATE_KINDS, FrameGate
from cranehil.rig.faults.plant_faults import PLANT_KINDS
from cranehil.rig.faults.signals import SIGNAL_KINDS
from cranehil.rig.faults.spec import KINDS
from cranehil.rig.operator.bundled import SUITE_DIR
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import build_nodes
from cranehil.runtime.node import HEALTHY

OPERATOR_KINDS = ("deadman_release",)   # the operator node reads it from its scenario
BABBLER_KINDS = ("babbling",)


def test_every_kind_is_made_to_happen_in_exactly_one_place():
    places = [GATE_KINDS, PLANT_KINDS, SIGNAL_KINDS, OPERATOR_KINDS, BABBLER_KINDS]
    assert sorted(k for place in places for k in place) == sorted(KINDS)


def _nodes(name: str, tmp_path):
    nodes, _, _ = build_nodes(load_scenario(str(SUITE_DIR / f"{name}.toml")), bus_codecs(), tmp_path / "x.mcap",
                              record=False)
    return {n.name: n for n in nodes}


def test_a_valve_fault_sits_in_that_valves_transceiver_only(tmp_path):
    nodes = _nodes("valve-silent", tmp_path)   # the extension valve: Valve3
    assert isinstance(nodes["Valve3"].transceiver, FrameGate)
    assert all(n.transceiver is HEALTHY for name, n in nodes.items() if name != "Valve3")


def test_sensor_and_plant_faults_go_to_the_plant_and_a_babbler_joins(tmp_path):
    assert _nodes("sensor-stuck", tmp_path)["Plant"].value_filter is not None
    assert _nodes("hose-burst", tmp_path)["Plant"].faults is not None
    nodes = _nodes("babbling", tmp_path)
    assert isinstance(nodes["Babbler"], BabblerNode) and "Observer" in nodes
    assert all(n.transceiver is HEALTHY for n in nodes.values())   # the others' traffic is untouched
