"""cranehil's nodes among a J1939 stack that cranehil did not write (the can-j1939 package) on one virtual bus, in
real time (its stack keeps wall-clock timers): it reads every valve's DM1, two DTCs by BAM reassembled by its own
transport protocol; it asks for the address claims and reads every valve's NAME by J1939-81's field rules; and when
it claims a valve's address with a NAME that wins, the valve yields (cannot claim, then silence) and the
controller reports the lost valve."""

import threading
import time
import uuid

import can
import j1939
import pytest
from j1939.diagnostic_messages import DtcLamp

from cranehil.dbc import dm1
from cranehil.dbc.codec import bus_codecs
from cranehil.dbc.vocabulary import Fmi
from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.model.crane import CRANE_DIR, JOINTS, load_crane
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from cranehil.rig.system.buses import bus_ports
from cranehil.runtime.runner import LocalRunner

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
CODECS = bus_codecs()
TOOL = 0xF9               # the peer's own address (a service tool's)
PGN_ADDRESS_CLAIMED = 0xEE00


class Peer:
    """can-j1939's ECU with one controller application at `address`, recording every frame on the bus and what
    its DM1 reader hands up."""

    def __init__(self, channel: str, address: int, name: j1939.Name, claim: bool):
        self.ecu = j1939.ElectronicControlUnit()
        self.ecu.connect(interface="virtual", channel=channel)
        self.ca = j1939.ControllerApplication(name, address, bypass_address_claim=not claim)
        self.ecu.add_ca(controller_application=self.ca)
        self.dm1: list[tuple[int, dict, list[dict]]] = []
        j1939.Dm1(self.ca).subscribe(lambda sa, lamps, dtcs, ts: self.dm1.append((sa, lamps, dtcs)))
        self.raw = can.Bus(interface="virtual", channel=channel)
        self.frames: list[can.Message] = []
        self.notifier = can.Notifier(self.raw, [self.frames.append])

    def claims(self) -> list[tuple[int, int, j1939.Name]]:
        """Every Address Claimed frame on the bus: its place in the order the frames came (the two stacks' time
        stamps are on different clocks), source address, the NAME as can-j1939 reads it."""
        return [(i, m.arbitration_id & 0xFF, j1939.Name(bytes=list(m.data))) for i, m in enumerate(self.frames)
                if (m.arbitration_id >> 8) & 0x3FF00 == PGN_ADDRESS_CLAIMED]

    def close(self) -> None:
        self.notifier.stop()
        self.raw.shutdown()
        self.ecu.disconnect()


def tool_name(function: int = 130) -> j1939.Name:
    return j1939.Name(arbitrary_address_capable=0, industry_group=j1939.Name.IndustryGroup.Industrial,
                      vehicle_system_instance=0, vehicle_system=0, function=function, function_instance=0,
                      ecu_instance=0, manufacturer_code=0x7FF, identity_number=99)


@pytest.fixture(scope="module")
def valves_among_a_peer(tmp_path_factory):
    """The four valves alone for 1.5 s: inputs never connected, valve 2's stored set unreadable (two DTCs);
    after 0.6 s the peer sends the global Request for Address Claimed."""
    store = tmp_path_factory.mktemp("store") / "valve-2.json"
    store.write_text("{not json")
    channel = f"peers-{uuid.uuid4().hex}"
    peer = Peer(channel, TOOL, tool_name(), claim=False)
    valves = [ValveNode(CRANE.joint(j), ValveSettings(n, 0x80 + n, store if n == 2 else None), CODECS)
              for n, j in enumerate(JOINTS)]
    request = threading.Timer(0.6, lambda: peer.ca.send_request(0, PGN_ADDRESS_CLAIMED, j1939.ParameterGroupNumber
                                                                .Address.GLOBAL))
    try:
        with bus_ports(f"virtual:{channel}", f"virtual:{channel}-rig") as ports:
            request.start()
            LocalRunner(valves, ports, 0.01).run_realtime(1.5)
        time.sleep(0.2)
    finally:
        request.cancel()
        peer.close()
    return peer, valves


@pytest.mark.slow
def test_the_peers_own_transport_and_dm1_parser_read_two_dtcs_by_bam(valves_among_a_peer):
    peer, _ = valves_among_a_peer
    by_sender = {sa: dtcs for sa, _, dtcs in peer.dm1}
    params = {"spn": dm1.SPN_PARAMETERS, "fmi": Fmi.OutOfCalibration, "oc": 1}
    inputs = {"spn": dm1.SPN_SENSOR, "fmi": Fmi.VoltageBelowNormal, "oc": 1}
    assert sorted(by_sender[0x82], key=lambda d: d["spn"]) == [inputs, params]   # reassembled by can-j1939
    assert all(by_sender[a] == [inputs] for a in (0x80, 0x81, 0x83))   # never connected: from the start
    lamps = next(lamps for sa, lamps, _ in peer.dm1 if sa == 0x82)
    assert lamps["awl"] == DtcLamp.ON
    bam = [m for m in peer.frames if m.arbitration_id == 0x1CECFF82]
    assert bam and bam[0].data[0] == 32 and bam[0].data[5:8] == bytes((0xCA, 0xFE, 0x00))


@pytest.mark.slow
def test_the_global_request_is_answered_by_every_valve_with_a_name_j1939_81_reads(valves_among_a_peer):
    peer, valves = valves_among_a_peer
    requests = [(i, m) for i, m in enumerate(peer.frames) if m.arbitration_id == 0x18EAFF00 | TOOL]   # global
    assert len(requests) == 1 and int.from_bytes(requests[0][1].data[:3], "little") == PGN_ADDRESS_CLAIMED
    asked = [requests[0][0]]
    answered = {}
    for t, sa, name in peer.claims():
        answered.setdefault(sa, []).append((t, name))
    assert set(answered) == {v.claim.address for v in valves}
    assert all(len(names) == 2 and names[0][0] < asked[0] < names[1][0] for names in answered.values())
    answered = {sa: [name for _, name in names] for sa, names in answered.items()}
    for valve in valves:
        name = answered[valve.claim.address][-1]
        fields = valve.claim.name_fields
        assert (name.identity_number, name.manufacturer_code, name.function, name.function_instance,
                name.industry_group, name.arbitrary_address_capable) == (
            fields["IdentityNumber"], fields["ManufacturerCode"], fields["Function"], fields["FunctionInstance"],
            fields["IndustryGroup"], fields["ArbitraryAddressCapable"])
        assert name.value == valve.claim.name
        on_wire = [int.from_bytes(m.data, "little") for m in peer.frames
                   if m.arbitration_id == 0x18EEFF00 | valve.claim.address]
        assert on_wire and set(on_wire) == {valve.claim.name}   # the 8 bytes as a peer compares them (reserved bit 0)
    assert len({answered[v.claim.address][-1].value for v in valves}) == 4   # four distinct NAMEs


@pytest.mark.slow
def test_a_peer_that_wins_a_valves_address_silences_it_and_the_controller_reports_the_lost_valve(tmp_path):
    """The peer claims valve 2's address 1.5 s into a short run with a NAME one function code below the valve's:
    the valve answers with cannot claim (from the null address, its own NAME) and is silent from then on; the
    controller goes to Fault with FaultValve set."""
    channel = f"claim-{uuid.uuid4().hex}"
    valve_name = ValveNode(CRANE.joint("elbow"), ValveSettings(2, 0x82), CODECS).claim
    winner = tool_name(function=valve_name.name_fields["Function"] - 1)
    peer = Peer(channel, 0x82, winner, claim=True)
    assert winner.value < valve_name.name
    text = load_scenario("line").text + '\n[[expect]]\ncontroller_mode = "Fault"\n'
    scenario_file = tmp_path / "line-claimed.toml"
    scenario_file.write_text(text.replace('name = "line"', 'name = "line-claimed"'))
    scenario = load_scenario(str(scenario_file), ["path.legs_m=[[0.3, 0.0]]", "settle_s=1.5"])
    claim = threading.Timer(1.5, peer.ca.start)
    try:
        claim.start()
        result = run_scenario(scenario, RunOptions(f"virtual:{channel}", f"virtual:{channel}-rig",
                                                   tmp_path / "claimed.mcap", realtime=True))
    finally:
        claim.cancel()
        peer.close()
    claims = peer.claims()
    theirs = min(t for t, sa, name in claims if sa == 0x82 and name.value == winner.value)
    cannot = [(t, name) for t, sa, name in claims if sa == j1939.ParameterGroupNumber.Address.NULL]
    assert len(cannot) == 1 and cannot[0][1].value == valve_name.name and cannot[0][0] > theirs
    own = {m.arbitration_id for m in peer.frames[:theirs] if m.arbitration_id & 0xFF == 0x82}
    after = [m for m in peer.frames[cannot[0][0] + 1:] if m.arbitration_id in own]
    assert len(own) >= 4 and after == []   # its status, flows and inputs before; nothing once it has yielded
    (verdict,) = result["expectations"]
    assert verdict["passed"] and 1.5 < verdict["measured"] < 3.0
