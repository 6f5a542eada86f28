"""Fuzzed frames on every identifier the valve listens to: random bytes (mostly rejected at the checksum), among
them well-formed parameter writes and unlock keys from random senders, and structure-aware frames (the right
length, counter and checksum, random values in range) that reach every handler: no crash, every frame accounted
for, every write refused and nothing written while locked, still controllable."""

import math
from collections import Counter

import can
import numpy as np
import pytest

from cranehil.dbc import j1939
from cranehil.dbc.errors import ProtocolError
from cranehil.dbc.vocabulary import ParamCommand, ParamStatus, UnlockResult, UnlockStep, ValveMode
from cranehil.runtime.node import Node
from tests.runtime.helpers import CODECS, private_ports

from .valve_rig import make_valve

PER_ID = 3000
LISTENED = [("machine", "AuxValveCommand_1"), ("machine", "JointVelocityReference_1"), ("machine", "ValveDamping_1"),
            ("machine", "ParamRequest_1"), ("machine", "ServiceUnlockRequest_1"), ("machine", "AddressClaimed"),
            ("machine", "Request"), ("rig", "ValveInputs_1")]
SERVICE_REQUESTS = ("ParamRequest_1", "ServiceUnlockRequest_1")
WRITES = (ParamCommand.Set, ParamCommand.Commit, ParamCommand.RestoreDefaults)   # all but Get


def service_request(rng, name):
    """The data of a well-formed (counter, checksum, values in range) parameter write or unlock step: a set of a
    random parameter to a random value, a commit, a restore; a seed request or a random (wrong) key."""
    codec = CODECS["machine"]
    spec = codec.message(name)
    if name.startswith("ParamRequest"):
        pid = int(rng.choice(sorted(spec.mux_values)))
        signal = next(s for s in spec.signals if s.mux_ids is not None and pid in s.mux_ids)
        values = {"Command": int(rng.choice(WRITES)), "ParamId": pid,
                  signal.name: float(rng.uniform(signal.minimum, signal.maximum))}
    else:
        values = {"Step": int(rng.choice([UnlockStep.RequestSeed, UnlockStep.SendKey])),
                  "Key": int(rng.integers(0, 2**32))}
    return codec.encode(name, {**values, "Counter": int(rng.integers(0, 16))})


def fuzz_frames(rng, bus, name):
    spec = CODECS[bus].message(name)
    for i in range(PER_ID):
        length = spec.length if i % 2 else int(rng.integers(0, 9))  # half of them with the right length
        data = bytes(rng.integers(0, 256, length, dtype=np.uint8))
        if i % 4 == 1 and name in SERVICE_REQUESTS:   # and of those, half well-formed
            data = service_request(rng, name)
        if spec.is_extended:
            source = int(rng.integers(0, 254))
            if name == "AddressClaimed" and source == 0x81:
                source = 0x82  # a real address conflict is its own test
            arb = j1939.make_id(int(rng.integers(0, 8)), spec.key, source, int(rng.integers(0, 256)))
        else:
            arb = spec.frame_id
        yield can.Message(arbitration_id=arb, data=data, is_extended_id=spec.is_extended)


def decoded_request(msg, name) -> int | None:
    """The command (parameter request) or step (unlock request) a fuzzed frame carries if it decodes, else None."""
    try:
        values = CODECS["machine"].decode_message(msg).values
    except ProtocolError:
        return None
    return int(values["Command" if name.startswith("ParamRequest") else "Step"])


def test_fuzzed_frames_are_survived_and_write_nothing():
    """Among the random bytes, well-formed writes and keys: every write the valve decodes, it refuses as locked
    (and none changes a parameter); no key unlocks it."""
    rng = np.random.default_rng(1234)
    valve = make_valve()
    ports = private_ports()
    valve.attach(ports)
    tool = Node("ServiceTool", CODECS, TOOL)   # hears the valve's answers
    replies = {"ParamResponse_1": [], "ServiceUnlockResponse_1": []}
    for name in replies:
        tool.subscribe("machine", name, handler=lambda d, now: replies[d.name].append(d.values))
    tool.attach(ports)
    before = dict(valve.params.values)
    handled, requests = Counter(), Counter()
    t = 0.0
    for bus, name in LISTENED:
        for msg in fuzz_frames(rng, bus, name):
            if name in SERVICE_REQUESTS:
                requests[(name, decoded_request(msg, name))] += 1
            valve.handle_frame(bus, msg)
            handled[name] += 1
            t += 0.001
            valve.tick(round(t, 3))
    tool.drain("machine")
    # every request but a read is a write (set, commit, restore, or a command the valve does not know)
    writes = sum(n for (name, cmd), n in requests.items()
                 if name == "ParamRequest_1" and cmd not in (None, ParamCommand.Get))
    unlocks = sum(n for (name, step), n in requests.items() if name == "ServiceUnlockRequest_1" and step is not None)
    assert writes >= PER_ID // 5 and requests[("ServiceUnlockRequest_1", UnlockStep.SendKey)] >= PER_ID // 10
    statuses = Counter(int(r["Status"]) for r in replies["ParamResponse_1"])
    assert statuses[ParamStatus.Locked] == writes   # each refused
    results = Counter(int(r["Result"]) for r in replies["ServiceUnlockResponse_1"])
    assert results[UnlockResult.Granted] == 0 and results.total() == unlocks   # each answered, none granted
    rejected = Counter()
    for (kind, _message), n in valve.errors.items():
        rejected[kind] += n
    print(f"fuzzed {sum(handled.values())} frames over {len(LISTENED)} identifiers; rejected by kind: "
          f"{dict(rejected)}")
    assert sum(handled.values()) == PER_ID * len(LISTENED)
    assert rejected["FrameLengthError"] > 0.4 * PER_ID * len(LISTENED) / 2
    assert rejected["ChecksumError"] > 0
    assert valve.params.values == before and valve.params.version == 0
    assert not valve.service.access.unlocked

    # still a working valve: a fresh valid command sequence drives the spool
    codec = CODECS["machine"]
    spec = codec.message("AuxValveCommand_1")
    for k in range(4):  # the first may meet a counter the fuzzer left for this source; the rest are a sequence
        data = codec.encode(spec.name, {"PortFlowCommand": 40, "ValveState": 1, "FailSafeMode": 0,
                                        "PortFlowCommandExt": 40, "Counter": k})
        valve.handle_frame("machine", can.Message(arbitration_id=codec.arbitration_id(spec, 0x20), data=data,
                                                  is_extended_id=True))
        t += 0.01
        valve.tick(round(t, 2))
    assert valve.mode == ValveMode.Operational and valve.spool_reference > 0.15


def valid_frames(rng, bus, name, count, source):
    """Frames that pass every integrity check (the right length, the next rolling counter, the checksum) with
    random values inside each signal's DBC range (for a multiplexed message, a random page): they reach the
    handler, which must cope with whatever they say."""
    codec = CODECS[bus]
    spec = codec.message(name)
    arb = codec.arbitration_id(spec, source)
    for i in range(count):
        page = int(rng.choice(sorted(spec.mux_values))) if spec.multiplexer is not None else None
        values = {}
        for s in spec.signals:
            if s.name in ("Checksum", "Counter") or (s.mux_ids is not None and page not in s.mux_ids):
                continue
            if s.is_multiplexer:
                values[s.name] = page
            elif s.choices:
                values[s.name] = int(rng.choice(sorted(s.choices)))
            else:
                raw = int(rng.integers(math.ceil((s.minimum - s.offset) / s.scale),
                                       math.floor((s.maximum - s.offset) / s.scale) + 1))
                values[s.name] = raw * s.scale + s.offset
        if spec.has_counter:
            values["Counter"] = i % 16
        yield can.Message(arbitration_id=arb, data=codec.encode(name, values), is_extended_id=spec.is_extended)


CONTROLLER, TOOL, PEER = 0x20, 0xF9, 0x82   # the valve's controller, a service tool, another valve
SOURCES = {"AuxValveCommand_1": CONTROLLER, "JointVelocityReference_1": CONTROLLER, "ValveDamping_1": CONTROLLER,
           "ParamRequest_1": TOOL, "ServiceUnlockRequest_1": TOOL, "AddressClaimed": PEER, "Request": CONTROLLER,
           "ValveInputs_1": None}


def _fuzz_valid(per_id: int, tick_every: int) -> tuple[object, int]:
    rng = np.random.default_rng(99)
    valve = make_valve()
    valve.attach(private_ports())
    before = dict(valve.params.values)
    fed, t = 0, 0.0
    for bus, name in LISTENED:
        for msg in valid_frames(rng, bus, name, per_id, SOURCES[name]):
            valve.handle_frame(bus, msg)
            fed += 1
            if fed % tick_every == 0:
                t += 0.01
                valve.tick(round(t, 2))
    assert valve.params.values == before   # locked: nothing the fuzzer said was written
    return valve, fed


def test_structure_aware_fuzzing_reaches_every_handler():
    valve, fed = _fuzz_valid(1200, 4)
    subs = {s.name: s for s in valve.subscriptions()}
    for _, name in LISTENED:
        sub = subs[name]
        assert sub.count >= 1000, (name, sub.count, sub.rejected)   # decoded and handled
        assert sub.count + sub.rejected + sub.foreign == 1200        # every frame accounted for
    assert fed == 1200 * len(LISTENED)


@pytest.mark.slow
def test_a_million_valid_looking_frames_are_survived_and_accounted_for():
    valve, fed = _fuzz_valid(125_000, 10)
    subs = {s.name: s for s in valve.subscriptions()}
    assert fed == 1_000_000
    assert sum(subs[name].count + subs[name].rejected + subs[name].foreign for _, name in LISTENED) == fed
    assert all(subs[name].count >= 100_000 for _, name in LISTENED)
