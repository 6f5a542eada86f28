"""dbc/INTERFACE.md, the hand-written guide for implementing a node, against the DBC and the code.

Every number the document states in a table (and the few in its prose that a reader acts on) is read from the
document and compared with the DBC (stock cantools and the project's codec) or with the code that decides it:
its constants, its defaults, the subscriptions and transmissions of the rig's nodes as built, and, for the
valve's modes and address claim, the valve itself driven frame by frame.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import inspect
import io
import math
import re
from pathlib import Path

import cantools
import pytest
from crc import Calculator, Crc8

from cranehil.dbc import dm1, j1939, transport
from cranehil.dbc.checksum import crc8_j1850, message_checksum
from cranehil.dbc.codec import bus_codecs
from cranehil.dbc.security import service_key
from cranehil.dbc.vocabulary import (
    FailSafeMode,
    Fmi,
    ParamCommand,
    ParamStatus,
    UnlockResult,
    UnlockStep,
    ValveMode,
    ValveProgram,
)
from cranehil.firmware_sim.address_claim import _LAYOUT, name_value
from cranehil.firmware_sim.parameters import FLOW_KEYS, factory_defaults
from cranehil.firmware_sim.valve_node import NULL_ADDRESS, VALVE_BASE_ADDRESS, ValveNode, ValveSettings
from cranehil.model.crane import CRANE_DIR, JOINTS, load_crane
from cranehil.rig.faults.observer import ObserverNode
from cranehil.rig.plant.plant_node import SPOOL_REF_STALE_S
from cranehil.rig.recording.recorder import RecorderNode
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import build_nodes
from cranehil.rig.system.node_names import NODE_NAMES
from cranehil.runtime.clock import TICK_S
from cranehil.runtime.frame import Frame
from cranehil.runtime.lockstep import STOP_TICK, LockstepTimeout
from cranehil.runtime.node import DEFAULT_STALE_CYCLES, Node
from cranehil.runtime.runner import serve_lockstep
from tests.runtime.helpers import private_ports

ROOT = Path(__file__).resolve().parents[2]
DOC_PATH = ROOT / "dbc" / "INTERFACE.md"
CRANE = load_crane(CRANE_DIR / "hmf680.toml")
VALVE_JOINT = {CRANE.joint(j).valve_number: j for j in JOINTS}
CODECS = bus_codecs()
MACHINE, RIG = CODECS["machine"], CODECS["rig"]
DB = {"machine": cantools.database.load_file(str(ROOT / "dbc" / "crane.dbc")),
      "rig": cantools.database.load_file(str(ROOT / "dbc" / "rig.dbc"))}
TIMEOUT_COLUMNS = ("message", "sender", "period ms", "time-out ms", "what the receiver does on time-out")
DTC_COLUMNS = ("SPN", "FMI", "raised by", "meaning")


# -- reading the document ------------------------------------------------------------------------------------

def doc() -> str:
    return DOC_PATH.read_text()


def section(title: str) -> str:
    """The body of the section headed exactly `title` (any level), up to the next heading of that level or
    above."""
    lines = doc().splitlines()
    for i, line in enumerate(lines):
        m = re.fullmatch(r"(#+) (.+)", line)
        if m and m[2] == title:
            level = len(m[1])
            body = []
            for later in lines[i + 1:]:
                h = re.match(r"(#+) ", later)
                if h and len(h[1]) <= level:
                    break
                body.append(later)
            return "\n".join(body)
    raise AssertionError(f"INTERFACE.md has no section headed {title!r}")


def prose(title: str) -> str:
    """A section's text with its line breaks and runs of spaces made single spaces, for the phrases read from it."""
    return " ".join(section(title).split())


def tables(text: str) -> list[tuple[tuple[str, ...], list[dict[str, str]]]]:
    """Every Markdown table in `text`: its header and its rows (cell text by column)."""
    out = []
    block: list[str] = []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            block.append(line)
            continue
        if len(block) >= 2:
            cells = [[c.strip() for c in row.strip().strip("|").split("|")] for row in block]
            header = tuple(cells[0])
            assert set("".join(cells[1])) <= set("-: "), f"not a table separator: {block[1]}"
            rows = []
            for row in cells[2:]:
                assert len(row) == len(header), f"table row with {len(row)} cells under {header}: {row}"
                rows.append(dict(zip(header, row, strict=True)))
            out.append((header, rows))
        block = []
    return out


def table(text: str, *columns: str) -> list[dict[str, str]]:
    """The one table in `text` with exactly these columns."""
    found = [rows for header, rows in tables(text) if header == columns]
    assert len(found) == 1, f"expected one table with columns {columns}, found {len(found)}"
    assert found[0], f"the table with columns {columns} is empty"
    return found[0]


def hex_bytes(cell: str) -> bytes:
    return bytes.fromhex(cell.replace("`", ""))


def leading_number(cell: str) -> float:
    m = re.match(r"-?(0x[0-9A-Fa-f]+|\d+(\.\d+)?)", cell)
    assert m, f"no number at the start of {cell!r}"
    return float(int(m[0], 0)) if "x" in m[0] else float(m[0])


def timeout_ms(cell: str) -> float | None:
    return None if cell == "none" else leading_number(cell)


def per_valve(name: str) -> str:
    """The name of a per-valve message as the document writes it: that of valve 0."""
    return re.sub(r"_Valve\d$", "_Valve0", re.sub(r"_\d$", "_0", name))


def copies(name: str) -> list[str]:
    """A per-valve message's four names (valve 0..3); any other message's own."""
    if re.search(r"(_|_Valve)0$", name):
        return [name[:-1] + str(n) for n in range(4)]
    return [name]


def dbc_message(bus: str, name: str):
    try:
        return DB[bus].get_message_by_name(name)
    except KeyError:
        raise AssertionError(f"INTERFACE.md names {name}, which {bus}'s DBC does not have") from None


# -- the rig's nodes as built, and what the code raises -----------------------------------------------------------

@pytest.fixture(scope="module")
def nodes(tmp_path_factory) -> dict[str, Node]:
    """Plant, valves, controller and operator of a lever-step scenario (the operator sends its levers), and the
    observer."""
    out = tmp_path_factory.mktemp("interface-doc") / "unused.mcap"
    built, _, _ = build_nodes(load_scenario("shoulder-steps"), CODECS, out, record=False)
    by_name = {n.name: n for n in built}
    by_name["Observer"] = ObserverNode(CRANE, CODECS)
    yield by_name
    for node in by_name.values():
        node.close()


def sent_name(node: Node, message: str) -> str:
    """The DBC's name of a message `node` sends: a per-sender copy (DM1_Valve2) where the DBC spells one out."""
    for copy, original in MACHINE.copies.items():
        if original == message and DB["machine"].get_message_by_name(copy).senders == [node.name]:
            return copy
    return message


# receiver time-outs, as the code has them (seconds), for the messages whose time-out changes what the receiver does
RECEIVER_TIMEOUTS = {
    ("machine", "AuxValveCommand_0"): lambda n: n["Valve0"].watchdog.timeout_s,
    ("machine", "JointVelocityReference_0"): lambda n: n["Valve0"].watchdog.timeout_s,
    ("machine", "OperatorCommand"): lambda n: n["Controller"].subscription("machine", "OperatorCommand").stale_after_s,
    **{("machine", s): (lambda n, s=s: n["Controller"].subscription("machine", s).stale_after_s)
       for s in ("SlewAngle", "ShoulderAngle", "ElbowAngle", "ExtensionLength", "BeamStrain")},
    ("machine", "ValveStatus_0"): lambda n: n["Controller"].subscription("machine", "ValveStatus_0").stale_after_s,
    ("rig", "SpoolReference_0"): lambda n: n["Plant"].subscription("rig", "SpoolReference_0").stale_after_s,
    ("rig", "ValveInputs_0"): lambda n: n["Valve0"].subscription("rig", "ValveInputs_0").stale_after_s,
}


def raised_dtcs() -> set[tuple[int, int, str]]:
    """(SPN, FMI, node) of every `dm1.Dtc(...)` the valve and the controller build, read from their source (and
    from `network_dtcs`, which both call)."""
    def dtcs_in(tree: ast.AST) -> set[tuple[int, int]]:
        out = set()
        for call in ast.walk(tree):
            if isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute) and call.func.attr == "Dtc":
                spn = call.args[0]
                assert isinstance(spn, ast.Attribute) and spn.attr.startswith("SPN_"), ast.unparse(call)
                fmis = {a.attr for a in ast.walk(call.args[1])
                        if isinstance(a, ast.Attribute) and isinstance(a.value, ast.Name) and a.value.id == "Fmi"}
                assert fmis, ast.unparse(call)
                out |= {(getattr(dm1, spn.attr), int(Fmi[f])) for f in fmis}
        return out

    diagnostics = ast.parse((ROOT / "cranehil" / "runtime" / "diagnostics.py").read_text())
    network = next(f for f in ast.walk(diagnostics) if isinstance(f, ast.FunctionDef) and f.name == "network_dtcs")
    out = set()
    for node, path in (("Valve", ROOT / "firmware_sim" / "valve_node.py"),
                       ("Controller", ROOT / "gateway" / "controller_node.py"),
                       ("Controller", ROOT / "gateway" / "supervisor.py")):
        source = path.read_text()
        pairs = dtcs_in(ast.parse(source)) | (dtcs_in(network) if "network_dtcs(self)" in source else set())
        out |= {(spn, fmi, node) for spn, fmi in pairs}
    return out


SAE_J1850 = Calculator(Crc8.SAEJ1850)   # the `crc` library's CRC-8 SAE J1850: not the project's


def crc8_of_the_crc_library(data: bytes) -> int:
    """CRC-8 SAE J1850 as an implementation cranehil did not write computes it."""
    return SAE_J1850.checksum(data)


# -- buses and addresses -------------------------------------------------------------------------------------------

def test_the_buses_bit_rates_and_identifiers():
    rows = {r["bus"]: r for r in table(section("Buses"), "bus", "DBC", "bit rate", "identifiers")}
    assert set(rows) == set(CODECS)
    for bus, codec in CODECS.items():
        rate = re.fullmatch(r"([\d.]+) (k|M)bit/s", rows[bus]["bit rate"])
        assert float(rate[1]) * {"k": 1e3, "M": 1e6}[rate[2]] == codec.bitrate, bus
        assert rows[bus]["DBC"].strip("`") == f"dbc/{'crane' if bus == 'machine' else 'rig'}.dbc"
        bits = int(re.match(r"(\d+)-bit", rows[bus]["identifiers"])[1])
        assert {29 if m.is_extended_frame else 11 for m in DB[bus].messages} == {bits}, bus
    assert "J1939" in rows["machine"]["identifiers"] and DB["machine"].dbc.attributes["ProtocolType"].value == "J1939"


def test_source_addresses_are_the_dbcs_station_addresses():
    rows = table(section("Source addresses"), "node", "source address")
    stated = {r["node"]: int(r["source address"], 16) for r in rows}
    in_dbc = {node.name: node.dbc.attributes["NmStationAddress"].value for node in DB["machine"].nodes}
    assert stated == in_dbc
    assert all(stated[f"Valve{n}"] == VALVE_BASE_ADDRESS + n for n in range(4))
    joints = dict(re.findall(r"(slew|shoulder|elbow|extension) \((\d)\)", section("Source addresses")))
    assert {j: CRANE.joint(j).valve_number for j in JOINTS} == {j: int(n) for j, n in joints.items()}


def test_sender_check_as_the_nodes_subscribe(nodes):
    text = section("Source addresses")
    controller_address = MACHINE.node_addresses["Controller"]
    assert f"address 0x{controller_address:02X}" in text
    for n in range(4):
        valve = nodes[f"Valve{n}"]
        subs = [s for s in valve.subscriptions() if s.bus == "machine"]
        assert {per_valve(s.name) for s in subs if s.sources == frozenset({controller_address})} == {
            "AuxValveCommand_0", "JointVelocityReference_0", "ValveDamping_0"}
        assert {per_valve(s.name) for s in subs if s.sources is None} == {
            "ParamRequest_0", "ServiceUnlockRequest_0", "AddressClaimed", "Request"}
    assert "ParamRequest, ServiceUnlockRequest, AddressClaimed and Request are taken from any sender" in \
        prose("Source addresses")
    controller = nodes["Controller"]
    for sub in controller.subscriptions():
        assert sub.sources == controller.dbc_senders(sub.bus, sub.name), sub.name
    window = numbers()["foreign-sender report window"]
    said = re.search(rf"DM1 \(SPN (\d+) FMI (\d+)\) for {window} after the last one", prose("Source addresses"))
    assert (int(said[1]), int(said[2])) == (dm1.SPN_FOREIGN_SENDER, Fmi.NetworkDataError)


# -- address claim ---------------------------------------------------------------------------------------------------

def test_the_valves_name_fields_and_bytes():
    text = section("Address claim")
    fields = table(text, "field", "bits", "value in a valve's NAME")
    spec = MACHINE.message("AddressClaimed")
    assert [r["field"] for r in fields] == [s.name for s in spec.signals]
    for n in range(4):
        claim = ValveNode(CRANE.joint(VALVE_JOINT[n]), ValveSettings(n, VALVE_BASE_ADDRESS + n), CODECS).claim
        for r in fields:
            start, length = map(int, r["bits"].split("+"))
            assert (start, length) == _LAYOUT[r["field"]] == (spec.by_name[r["field"]].start,
                                                               spec.by_name[r["field"]].length)
            value = n if r["value in a valve's NAME"] == "the valve number n" else int(r["value in a valve's NAME"])
            assert claim.name_fields[r["field"]] == value, r["field"]
    rows = table(text, "valve", "identifier", "NAME", "data bytes")
    assert [r["valve"] for r in rows] == [f"Valve{n}" for n in range(4)]
    for n, r in enumerate(rows):
        claim = ValveNode(CRANE.joint(VALVE_JOINT[n]), ValveSettings(n, VALVE_BASE_ADDRESS + n), CODECS).claim
        assert int(r["identifier"], 16) == MACHINE.arbitration_id(spec, claim.address)
        assert int(r["NAME"], 16) == claim.name == name_value(claim.name_fields)
        data = hex_bytes(r["data bytes"])
        assert data == MACHINE.encode("AddressClaimed", claim.name_fields) == claim.name.to_bytes(8, "little")
        assert DB["machine"].decode_message(MACHINE.arbitration_id(spec, claim.address), data) == {
            k: v for k, v in claim.name_fields.items()}
    cannot = int(re.search(r"cannot-claim from valve 0 has the identifier (0x[0-9A-F]+)", text)[1], 16)
    assert cannot == MACHINE.arbitration_id(spec, NULL_ADDRESS) and j1939.source_of(cannot) == 0xFE
    text = prose("Address claim")
    assert int(re.search(r"AddressClaimed \(PGN (0x[0-9A-F]+), to 0xFF\)", text)[1], 16) == spec.key
    m = re.search(r"Request \(PGN (0x[0-9A-F]+), (\d) bytes, RequestedPGN = (0x[0-9A-F]+)\)", text)
    request = MACHINE.message("Request")
    assert (int(m[1], 16), int(m[2]), int(m[3], 16)) == (request.key, request.length, spec.key)


class Tap(Node):
    """Hears every frame on the ports it shares with the node under test."""

    def frames(self, bus: str = "machine") -> list:
        out = list(self.inboxes[bus])
        self.inboxes[bus].clear()
        return out


def valve_on_bus(number: int = 0) -> tuple[ValveNode, Tap]:
    valve = ValveNode(CRANE.joint(VALVE_JOINT[number]), ValveSettings(number, VALVE_BASE_ADDRESS + number), CODECS)
    tap = Tap("Tap", CODECS)
    ports = private_ports()
    valve.attach(ports)
    tap.attach(ports)
    return valve, tap


def deliver(node: Node, name: str, values: dict, source: int, now: float, destination: int | None = None) -> None:
    node.now = now
    msg = MACHINE.encode_frame(name, values, source=source, destination=destination)
    node.handle_frame("machine", Frame(now, msg.arbitration_id, True, bytes(msg.data)))


def test_address_claim_and_conflict_as_the_document_says():
    valve, tap = valve_on_bus(0)
    claim_id = MACHINE.arbitration_id(MACHINE.message("AddressClaimed"), 0x80)
    valve.tick(0.0)
    tap.frames("rig")
    first = tap.frames()
    assert first[0].arbitration_id == claim_id, "the claim is the valve's first frame"
    assert len(first) > 1, "cyclic messages start in the same cycle"
    request = {"RequestedPGN": MACHINE.message("AddressClaimed").key}
    for destination, answered in ((0xFF, True), (0x80, True), (0x81, False)):
        deliver(valve, "Request", request, 0xF9, 0.001, destination)
        assert [f.arbitration_id for f in tap.frames()] == ([claim_id] if answered else [])
    fields = dict(valve.claim.name_fields)
    deliver(valve, "AddressClaimed", {**fields, "IdentityNumber": 1}, 0x80, 0.002)   # a higher NAME
    assert [f.arbitration_id for f in tap.frames()] == [claim_id]
    deliver(valve, "AddressClaimed", {**fields, "IdentityNumber": 1}, 0x81, 0.003)   # another address
    assert tap.frames() == []
    deliver(valve, "AddressClaimed", {**fields, "Function": fields["Function"] - 1}, 0x80, 0.004)   # lower
    cannot = tap.frames()
    assert [f.arbitration_id for f in cannot] == [MACHINE.arbitration_id(MACHINE.message("AddressClaimed"), 0xFE)]
    assert bytes(cannot[0].data) == valve.claim.name.to_bytes(8, "little")
    valve.tick(0.01)
    rig = tap.frames("rig")
    assert tap.frames("machine") == [], "then nothing on the machine bus"
    assert [RIG.lookup(f.arbitration_id, False).name for f in rig] == ["SpoolReference_0"]   # its wire: neutral
    assert RIG.decode(rig[0].arbitration_id, bytes(rig[0].data), False).values["SpoolReference"] == 0.0
    assert valve.mode == ValveMode.Fault
    deliver(valve, "Request", request, 0xF9, 0.011)
    assert [j1939.source_of(f.arbitration_id) for f in tap.frames()] == [0xFE]


# -- cyclic messages and time-outs ---------------------------------------------------------------------------------

def test_period_table_matches_the_dbc_and_what_the_nodes_send(nodes):
    rows = table(section("Cyclic messages and time-outs"), *TIMEOUT_COLUMNS)
    by_name = {r["message"]: r for r in rows}
    assert len(by_name) == len(rows), "one row per message"
    for r in rows:
        for name in copies(r["message"]):
            msg = dbc_message("machine", name)
            assert msg.cycle_time == int(r["period ms"]), name
        sender = r["sender"]
        assert sender in dbc_message("machine", r["message"]).senders, r["message"]
    controller_cyclic = {per_valve(m.name) for m in DB["machine"].messages
                         if "Controller" in m.senders and m.cycle_time}
    assert controller_cyclic <= set(by_name), controller_cyclic - set(by_name)
    for name in ("Controller", "Operator", "Valve0", "Valve1", "Valve2", "Valve3", "Plant"):
        for c in nodes[name]._cyclic:
            if c.bus != "machine":
                continue
            row = by_name.get(per_valve(sent_name(nodes[name], c.spec.name)))
            assert row is not None, f"{name} sends {c.spec.name} every {c.period_s} s: no row"
            assert c.period_s * 1000 == pytest.approx(float(row["period ms"]))
    damping = {c.spec.name for c in nodes["Controller"]._cyclic if c.spec.name.startswith("ValveDamping_")}
    said = re.search(r"only to valves (\d) and (\d) \((\w+), (\w+)\)", by_name["ValveDamping_0"][TIMEOUT_COLUMNS[4]])
    assert damping == {f"ValveDamping_{said[1]}", f"ValveDamping_{said[2]}"}
    assert [CRANE.joint(said[3]).valve_number, CRANE.joint(said[4]).valve_number] == [int(said[1]), int(said[2])]


@pytest.mark.parametrize("bus, title", [("machine", "Cyclic messages and time-outs"), ("rig", "Rig bus")])
def test_time_outs_are_the_codes(nodes, bus, title):
    rows = table(section(title), *TIMEOUT_COLUMNS)
    for r in rows:
        for name in copies(r["message"]):
            assert dbc_message(bus, name).cycle_time == int(r["period ms"]), name
        assert r["sender"] in dbc_message(bus, r["message"]).senders
        stated = timeout_ms(r["time-out ms"])
        code = RECEIVER_TIMEOUTS.get((bus, r["message"]))
        if stated is None:
            assert code is None, f"{r['message']}: the code has a time-out, the document says none"
            continue
        assert code is not None, f"{r['message']}: a time-out the test cannot trace to the code"
        assert stated == pytest.approx(code(nodes) * 1000), r["message"]
    if bus == "machine":
        valves = [nodes[f"Valve{n}"] for n in range(4)]
        assert {v.watchdog.timeout_s for v in valves} == {factory_defaults(CRANE.joint("slew"))["CommandTimeout"]}
        for name in ("OperatorCommand", "SlewAngle", "ShoulderAngle", "ElbowAngle", "ExtensionLength", "BeamStrain",
                     "ValveStatus_0"):
            sub = nodes["Controller"].subscription("machine", name)
            assert sub.stale_after_s == pytest.approx(DEFAULT_STALE_CYCLES * MACHINE.message(name).cycle_time_s)
        cycles = re.search(r"goes stale after (\d+) cycle times", prose(title))
        assert int(cycles[1]) == DEFAULT_STALE_CYCLES
    else:
        assert nodes["Plant"].subscription("rig", "SpoolReference_0").stale_after_s == SPOOL_REF_STALE_S


# -- the valve -------------------------------------------------------------------------------------------------------

def test_valve_modes_are_the_dbcs():
    rows = table(section("The valve"), "Mode", "name", "the valve is in it when", "spool reference")
    assert {int(r["Mode"]): r["name"] for r in rows} == {int(m): m.name for m in ValveMode}
    programs = dict(re.findall(r"\*\*(\w+) program\*\* \((\w+)\)", section("The valve")))
    assert programs == {"Factory": "AuxValveCommand", "JointVelocity": "JointVelocityReference"}
    assert {p.name for p in ValveProgram} >= set(programs)


def numbers() -> dict[str, str]:
    return {r["what"]: r["value"] for r in table(section("Numbers and where they live"),
                                                  "what", "value", "where in the code")}


def test_valve_modes_and_transitions_frame_by_frame():
    """Init until two valid commands, Operational, FailSafe after the time-out, Operational again after a fresh
    pair; a foreign sender and a frozen counter are reported; all with the document's numbers."""
    timeouts = {r["message"]: r for r in table(section("Cyclic messages and time-outs"), *TIMEOUT_COLUMNS)}
    timeout_s = timeout_ms(timeouts["AuxValveCommand_0"]["time-out ms"]) / 1000
    period_s = int(timeouts["AuxValveCommand_0"]["period ms"]) / 1000
    needed = int(numbers()["valid commands to become Operational"])
    cycle_s = leading_number(numbers()["valve cycle"]) / 1000
    valve, _ = valve_on_bus(0)
    counter = iter(range(10_000))
    values = {"PortFlowCommand": 0, "ValveState": 1, "FailSafeMode": 0, "PortFlowCommandExt": 0}

    def command(now: float, source: int = 0x20, count: int | None = None) -> None:
        deliver(valve, "AuxValveCommand_0", {**values, "Counter": (next(counter) if count is None else count) % 16},
                source, now)
        valve.tick(now)

    valve.tick(0.0)
    assert valve.mode == ValveMode.Init
    t = 0.0
    for _ in range(needed):
        assert valve.mode == ValveMode.Init
        t += period_s
        command(t)
    assert valve.mode == ValveMode.Operational
    last = t
    while valve.mode == ValveMode.Operational:
        t += cycle_s
        valve.tick(t)
        assert t < 10.0
    assert valve.mode == ValveMode.FailSafe
    assert timeout_s < t - last <= timeout_s + cycle_s + 1e-9
    assert valve.spool_reference == 0.0 and valve._status(t)["FaultCommandTimeout"] == 1
    assert (dm1.SPN_COMMAND_TIMEOUT, Fmi.AbnormalUpdateRate) in {(d.spn, d.fmi) for d in valve.dtcs()}
    for _ in range(needed):
        assert valve.mode == ValveMode.FailSafe
        t += period_s
        command(t)
    assert valve.mode == ValveMode.Operational
    t += period_s
    command(t, source=0x21)
    assert (dm1.SPN_FOREIGN_SENDER, Fmi.NetworkDataError) in {(d.spn, d.fmi) for d in valve.dtcs()}
    frozen = next(counter) % 16
    t += period_s
    command(t, count=frozen)
    t += period_s
    command(t, count=frozen)   # the same counter again: a frozen sender
    assert (dm1.SPN_COMMAND_SEQUENCE, Fmi.NetworkDataError) in {(d.spn, d.fmi) for d in valve.dtcs()}
    assert valve.mode == ValveMode.Operational, "an invalid command alone does not change the mode"


# -- counters and CRC ------------------------------------------------------------------------------------------------

def test_counter_table_matches_the_dbc_and_the_checkers(nodes):
    rows = table(section("Counters and CRC"), "message", "sender", "counter bits", "checksum byte",
                 "counter checked by")
    with_counter = {per_valve(m.name) for m in DB["machine"].messages if "Counter" in [s.name for s in m.signals]}
    assert {r["message"] for r in rows} == with_counter
    checked: dict[str, set[str]] = {}
    for node in nodes.values():
        for sub in node.subscriptions():
            if sub.check_sequence:
                checked.setdefault(per_valve(sub.name), set()).add(re.sub(r"^Valve\d$", "Valve0", node.name))
    for r in rows:
        for name in copies(r["message"]):
            msg = dbc_message("machine", name)
            counter = msg.get_signal_by_name("Counter")
            assert r["counter bits"] == f"{counter.start}+{counter.length}", name
            spec = MACHINE.message(name)
            assert (None if r["checksum byte"] == "none" else int(r["checksum byte"])) == spec.checksum_byte, name
        assert r["sender"] in dbc_message("machine", r["message"]).senders
        by = set() if r["counter checked by"].startswith("none") else set(r["counter checked by"].split(", "))
        assert by == checked.get(r["message"], set()), r["message"]
    text = section("Counters and CRC")
    assert "4 bits" in text
    assert {c.length for m in DB["machine"].messages for c in m.signals if c.name == "Counter"} == {4}
    step = re.search(r"a frame whose counter is 1 or (\d) ahead", prose("Counters and CRC"))
    assert int(step[1]) == int(numbers()["counter max step"])


def test_the_crc_is_crc8_sae_j1850():
    text = section("Counters and CRC")
    m = re.search(r"polynomial (0x[0-9A-F]+), initial value (0x[0-9A-F]+), final\s+XOR (0x[0-9A-F]+)", text)
    assert tuple(int(x, 16) for x in m.groups()) == (0x1D, 0xFF, 0xFF)
    assert crc8_of_the_crc_library(b"123456789") == 0x4B   # the standard check value
    for data in (b"", b"\x00", b"123456789", bytes(range(256)), b"\xff" * 11):
        assert crc8_j1850(data) == crc8_of_the_crc_library(data)


def test_worked_example():
    text = section("Worked example")
    spec = MACHINE.message("AuxValveCommand_0")
    signals = table(text, "signal", "value", "raw")
    values = {r["signal"]: leading_number(r["value"]) for r in signals}
    raw = {r["signal"]: int(r["raw"]) for r in signals}
    items = {r["item"]: r["value"] for r in table(text, "item", "value")}
    source = int(items["source address"], 16)
    identifier = int(items["identifier"], 16)
    data = hex_bytes(items["frame data"])
    checksum = int(items["checksum"], 16)
    # the project's codec encodes the stated values to exactly these bytes, from the stated source
    assert source == MACHINE.node_addresses["Controller"]
    frame = MACHINE.encode_frame("AuxValveCommand_0", values, source=source)
    assert frame.arbitration_id == identifier and bytes(frame.data) == data
    assert j1939.pgn_of(identifier) == int(items["PGN"], 16) == spec.key and j1939.source_of(identifier) == source
    # the byte table spells out the same bytes
    assert bytes(int(r["hex"], 16) for r in table(text, "byte", "content", "hex")) == data
    # before the checksum: the checksum byte still all ones; every bit no signal covers is 1
    before = hex_bytes(items["data before the checksum"])
    assert before == data[:spec.checksum_byte] + b"\xff" + data[spec.checksum_byte + 1:]
    used = 0
    for s in dbc_message("machine", "AuxValveCommand_0").signals:
        used |= ((1 << s.length) - 1) << s.start
    unused = ((1 << 64) - 1) & ~used
    assert unused and int.from_bytes(before, "little") & unused == unused, "unused bits are sent as 1"
    # the CRC input and the checksum, three ways
    crc_input = hex_bytes(items["CRC input"])
    assert crc_input == spec.key.to_bytes(3, "little") + data[:7]
    assert crc8_j1850(crc_input) == checksum == message_checksum(spec.key, data, spec.checksum_byte)
    assert crc8_of_the_crc_library(crc_input) == checksum == data[spec.checksum_byte]
    # stock cantools decodes the frame to the stated values (and raw values)
    db = DB["machine"]
    for decoded in (db.decode_message("AuxValveCommand_0", data, decode_choices=False),
                    db.decode_message(identifier, data, decode_choices=False)):
        assert {k: v for k, v in decoded.items() if k != "Checksum"} == pytest.approx(values)
        assert decoded["Checksum"] == checksum
    assert {k: v for k, v in db.decode_message("AuxValveCommand_0", data, decode_choices=False, scaling=False).items()
            if k != "Checksum"} == raw
    # and the labels are the DBC's
    for r in signals:
        label = re.search(r"\((\w+)\)", r["value"])
        if label:
            choices = db.get_message_by_name("AuxValveCommand_0").get_signal_by_name(r["signal"]).choices
            assert str(choices[int(raw[r["signal"]])]) == label[1]
    assert MACHINE.decode(identifier, data, True).values["Counter"] == values["Counter"]


# -- service access and parameters ---------------------------------------------------------------------------------

def test_unlock_key_algorithm_and_example():
    text = section("Service access and parameters")
    block = re.search(r"```\n(.*?)```", text, re.S)[1]
    secret = int(re.search(r"seed XOR (0x[0-9A-F]+)", block)[1], 16)
    rotations = [int(r) for r in re.search(r"for r in ([\d, ]+):", block)[1].split(",")]
    mul, add = (int(x, 16) for x in re.search(r"\* (0x[0-9A-F]+) \+ (0x[0-9A-F]+)\)", block).groups())

    def key(seed: int) -> int:
        x = seed ^ secret
        for r in rotations:
            x = ((((x << r) | (x >> (32 - r))) & 0xFFFFFFFF) * mul + add) & 0xFFFFFFFF
        return x

    for seed in (1, 0x12345678, 0xDEADBEEF, 0xFFFFFFFF, 0x80000000):
        assert key(seed) == service_key(seed)
    for r in table(text, "seed", "key"):
        assert service_key(int(r["seed"], 16)) == int(r["key"], 16)


def test_service_values_are_the_dbcs():
    text = prose("Service access and parameters")
    unlock, params = text.split("**Parameters**")
    pairs = re.findall(r"(\d+) \((\w+)\)", unlock)
    for value, name in pairs:
        enum = next(e for e in (UnlockStep, UnlockResult) if name in e.__members__)
        assert int(enum[name]) == int(value), name
    assert {n for _, n in pairs} >= {m.name for m in UnlockStep} | {m.name for m in UnlockResult}
    found = re.findall(r"(\d+) ([A-Z]\w+)[,.)\s]", params)
    for value, name in found:
        enum = next((e for e in (ParamCommand, ParamStatus, FailSafeMode, ValveProgram) if name in e.__members__), None)
        assert enum is not None, name
        assert int(enum[name]) == int(value), name
    assert {n for _, n in found} >= {m.name for m in ParamCommand} | {m.name for m in ParamStatus}
    n = numbers()
    assert re.search(rf"After {n['unlock attempts']} wrong keys: 4 \(LockedOut\) for {n['unlock lockout']}", unlock)


def test_parameter_table_matches_the_dbc_and_the_defaults():
    text = section("Service access and parameters")
    spec = MACHINE.message("ParamRequest_0")
    defs = {next(iter(s.mux_ids)): s for s in spec.signals if s.mux_ids}
    rows = table(text, "ParamId", "parameter", "range", "default")
    flow = {i for i, s in defs.items() if s.name in FLOW_KEYS}
    assert {int(r["ParamId"]) for r in rows} == set(defs) - flow
    first, last = map(int, re.search(r"ParamIds (\d+)\.\.(\d+) are the flow characteristic", text).groups())
    assert flow == set(range(first, last + 1))
    for j in JOINTS:
        defaults = factory_defaults(CRANE.joint(j))
        for r in rows:
            s = defs[int(r["ParamId"])]
            assert r["parameter"] == s.name
            lo, hi, unit = re.fullmatch(r"(-?[\d.]+) \.\. (-?[\d.]+)(?: (.+))?", r["range"]).groups()
            assert (float(lo), float(hi)) == (s.minimum, s.maximum), s.name
            assert (unit or "") == ("" if s.unit in ("", "1") else s.unit), s.name
            assert float(r["default"]) == defaults[s.name], s.name
    assert float(re.search(r"gives a request ([\d.]+) s", prose("Service access and parameters"))[1]) == leading_number(
        numbers()["service tool request time-out"])


# -- DTCs and DM1 ----------------------------------------------------------------------------------------------------

def test_dtc_table_is_what_the_code_raises():
    rows = table(section("Diagnostics (DM1)"), *DTC_COLUMNS)
    stated = {(int(r["SPN"]), int(r["FMI"]), who) for r in rows for who in r["raised by"].split(", ")}
    assert stated == raised_dtcs()
    spns = {v for k, v in vars(dm1).items() if k.startswith("SPN_")}
    assert {int(r["SPN"]) for r in rows} == spns
    assert {int(r["FMI"]) for r in rows} <= {int(f) for f in Fmi}


def test_dm1_timing_lamps_and_examples():
    text = section("Diagnostics (DM1)")
    flat = prose("Diagnostics (DM1)")
    every = int(re.search(r"sends DM1 every (\d+) ms", flat)[1])
    assert {dbc_message("machine", name).cycle_time for name in ("DM1", *copies("DM1_Valve0"))} == {every}
    assert int(re.search(r"capped at (\d+)", flat)[1]) == dm1.dm1_values([dm1.Dtc(1, 1, 10**6)])["OccurrenceCount"]
    assert int(re.search(r"BAM \(ControlByte (\d+)", flat)[1]) == transport.TpControl.BAM
    assert "More than one" in text and dm1.SINGLE_FRAME_DTCS == 1
    previous: list[dm1.Dtc] = []
    for r in table(text, "case", "identifier", "data"):
        case, identifier, data = r["case"], int(r["identifier"], 16), hex_bytes(r["data"])
        source = MACHINE.node_addresses[re.match(r"(\w+),", case)[1]]
        dtcs = previous if ", same," in case else [
            dm1.Dtc(int(spn), int(fmi), int(count) if count else 1)
            for spn, fmi, count in re.findall(r"SPN (\d+) FMI (\d+)(?:, count (\d+))?", case)]
        previous = dtcs
        values = dm1.dm1_values(dtcs, amber=bool(dtcs))
        if "TP.CM" in case:
            message = dm1.payload(dtcs, values)
            assert len(message) == 2 + 4 * len(dtcs)
            expected = ("TP_CM", transport.bam_values(dm1.PGN_DM1, message))
        elif "TP.DT" in case:
            k = int(re.search(r"TP\.DT (\d+)", case)[1])
            expected = ("TP_DT", transport.dt_values(k, transport.packets(dm1.payload(dtcs, values))[k - 1]))
        else:
            expected = ("DM1", values)
        frame = MACHINE.encode_frame(*expected, source=source)
        assert (frame.arbitration_id, bytes(frame.data)) == (identifier, data), case
    spacing = re.search(r"at least (\d+) ms apart, the first (\d+) ms after the TP.CM", flat)
    assert int(spacing[1]) == int(spacing[2]) == round(MACHINE.message("TP_DT").min_interval_s * 1000)
    assert int(re.search(r"after (\d+) ms without a packet", flat)[1]) == round(transport.T1_S * 1000)


# -- the rig bus -----------------------------------------------------------------------------------------------------

def test_rig_messages_and_who_reads_them(nodes):
    text = section("Rig bus")
    recorder = RecorderNode(CODECS, io.BytesIO(), attachments=[], metadata={}, background=False)
    try:
        for r in table(text, "message", "id", "length", "sender", "read by"):
            for n, name in enumerate(copies(r["message"])):
                msg = dbc_message("rig", name)
                assert msg.frame_id == int(r["id"], 16) + n and msg.length == int(r["length"]), name
                assert msg.senders == [re.sub(r"^Valve0$", f"Valve{n}", r["sender"])], name
            readers = {node.name for node in nodes.values()
                       if any(s.bus == "rig" and s.name == r["message"] for s in node.subscriptions())}
            if recorder.hears("rig", False, dbc_message("rig", r["message"]).frame_id):
                readers.add("Recorder")
            assert set(r["read by"].split(", ")) == readers, r["message"]
    finally:
        recorder.close()
    assert not [s for s in nodes["Controller"].subscriptions() if s.bus == "rig"], "a controller reads no rig frame"
    ids = re.search(r"ids (0x[0-9A-F]+) \+ n and (0x[0-9A-F]+) \+ n", prose("Rig bus"))
    for n in range(4):
        assert RIG.message(f"SpoolReference_{n}").frame_id == int(ids[1], 16) + n
        assert RIG.message(f"ValveInputs_{n}").frame_id == int(ids[2], 16) + n


# -- lockstep --------------------------------------------------------------------------------------------------------

def test_lockstep_frames_and_layout():
    text = section("Lockstep")
    rows = table(text, "message", "id", "length", "sender")
    acks = {m.name for m in DB["rig"].messages if m.name.startswith("TickAck_")}
    assert {r["message"] for r in rows} == acks | {"Tick"}
    for r in rows:
        msg = dbc_message("rig", r["message"])
        assert (msg.frame_id, msg.length, msg.senders) == (int(r["id"], 16), int(r["length"]), [r["sender"]])
    layout = table(text, "signal", "bits", "meaning in Tick", "meaning in TickAck_N")
    for name in ("Tick", *acks):
        signals = dbc_message("rig", name).signals
        assert [(s.name, f"{s.start}+{s.length}") for s in signals] == [(r["signal"], r["bits"]) for r in layout]
        assert all(not s.is_signed and s.scale == 1 and s.offset == 0 and s.byte_order == "little_endian"
                   for s in signals)
    flat = prose("Lockstep")
    m = re.search(r"Tick\((\d+), (\d+)\) is `([0-9A-F ]+)`", flat)
    assert RIG.encode("Tick", {"TickNumber": int(m[1]), "MachineFrames": int(m[2])}) == hex_bytes(m[3])
    assert DB["rig"].decode_message("Tick", hex_bytes(m[3])) == {"TickNumber": int(m[1]), "MachineFrames": int(m[2])}
    assert int(re.search(r"TickNumber × (\d+) ms", flat)[1]) == round(TICK_S * 1000)
    assert int(re.search(r"(0x[0-9A-F]{8}): stop", text)[1], 16) == STOP_TICK
    assert int(re.search(r"Tick\((0x[0-9A-F]+), the sum of the last acks\)", flat)[1], 16) == STOP_TICK
    assert re.search(r"id (0x[0-9A-F]+)\) on the rig bus", flat)[1] == f"0x{RIG.message('Tick').frame_id:03X}"
    assert set(NODE_NAMES) <= {a.removeprefix("TickAck_") for a in acks}
    with pytest.raises(ValueError, match="no TickAck_Observer in the rig DBC"):   # a process of its own needs one
        serve_lockstep(Node("Observer", CODECS), private_ports(), TICK_S)
    template = re.search(r'fails with "(lockstep: no acknowledgement of tick k from N within T s)"', flat)[1]
    assert str(LockstepTimeout("acknowledgement of tick 7", ["Controller"], 5.0)) == \
        template.replace(" k ", " 7 ").replace(" N ", " Controller ").replace(" T ", " 5 ")
    n = numbers()
    master, up = n["master's ack time-out"], n["`cranehil up` ack time-out"]
    participant, node = n["participant's tick time-out"], n["`cranehil node` tick time-out"]
    assert f"({master} by default; `cranehil up --tick-timeout`, {up})" in flat
    assert f"({participant} by default; `cranehil node --tick-timeout`, {node}," in flat


def test_joining_lockstep_and_real_time_as_the_commands_take_them(capsys):
    from cranehil.cli import main
    flat = prose("Lockstep")
    commands = re.findall(r"`cranehil (\w+) --join Controller`", flat)
    assert set(commands) == {"run", "up", "test"}
    for command in commands:
        parser = argparse.ArgumentParser()
        sub = parser.add_subparsers()
        importlib.import_module(f"cranehil.commands.{command}").register(sub)
        assert any("--join" in a.option_strings for a in sub.choices[command]._actions), command
    assert "`--join` and `--realtime` do not go together" in flat
    buses = ["--bus", "virtual:interface-doc-m", "--rig-bus", "virtual:interface-doc-r"]
    for argv in (["run", "line", "--join", "Controller", "--realtime"],
                 ["up", "line", *buses, "--join", "Controller", "--realtime"]):
        assert main(argv) == 2 and "--join takes part in lockstep; without --realtime" in capsys.readouterr().err
    assert "`cranehil up` without `--realtime` needs every node emulated or joined" in flat
    assert main(["up", "line", *buses, "--emulate", "plant,valves,operator,recorder"]) == 2
    assert "lockstep needs every node emulated or joined (Controller" in capsys.readouterr().err


# -- the numbers table -----------------------------------------------------------------------------------------------

UNITS = {"": 1.0, "ms": 1e-3, "s": 1.0, "bar": 1e5, "rad": 1.0, "m": 1.0, "V": 1.0, "cycle times": 1.0}


def code_value(where: str):
    """The value at `where`: a module attribute (a.b.NAME, a.b.Class.attr, a.b.NAME['key']), a parameter's
    default (a.b.function(param)), a command's option default (cranehil.commands.X `--option`) or a DBC
    attribute (crane.dbc MESSAGE GenMsgDelayTime), in SI units."""
    m = re.fullmatch(r"crane\.dbc (\w+) GenMsgDelayTime", where)
    if m:
        return MACHINE.message(m[1]).min_interval_s
    m = re.fullmatch(r"(cranehil\.commands\.(\w+)) `(--[\w-]+)`", where)
    if m:
        parser = argparse.ArgumentParser()
        sub = parser.add_subparsers()
        importlib.import_module(m[1]).register(sub)
        return next(a.default for a in sub.choices[m[2]]._actions if m[3] in a.option_strings)
    m = re.fullmatch(r"([\w.]+?)(?:\((\w+)\))?(?:\['(\w+)'\])?", where)
    assert m, f"cannot read {where!r}"
    path, param, key = m.groups()
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
            break
        except ModuleNotFoundError:
            continue
    for attr in parts[i:]:
        obj = getattr(obj, attr)
    if param:
        obj = inspect.signature(obj).parameters[param].default
    if key:
        obj = obj[key]
    return obj


def test_numbers_are_the_codes():
    rows = table(section("Numbers and where they live"), "what", "value", "where in the code")
    for r in rows:
        code = code_value(r["where in the code"])
        m = re.fullmatch(r"(0x[0-9A-Fa-f]+|\d+(?:\.\d+)?) ?(.*)", r["value"])
        assert m and m[2] in UNITS, r["value"]
        stated = int(m[1], 16) if m[1].startswith("0x") else float(m[1]) * UNITS[m[2]]
        assert math.isclose(stated, code, rel_tol=1e-9, abs_tol=1e-12), f"{r['what']}: {r['value']} vs {code}"
