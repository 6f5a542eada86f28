"""Fuzzed frames on every identifier the valve listens to: no crash, nothing written, still controllable."""

from collections import Counter

import can
import numpy as np

from cranehil.dbc import j1939
from cranehil.dbc.vocabulary import ValveMode
from tests.runtime.helpers import CODECS, private_ports

from .valve_rig import make_valve

PER_ID = 3000
LISTENED = [("machine", "AuxValveCommand_1"), ("machine", "JointVelocityReference_1"), ("machine", "ValveDamping_1"),
            ("machine", "ParamRequest_1"), ("machine", "ServiceUnlockRequest_1"), ("machine", "AddressClaimed"),
            ("machine", "Request"), ("rig", "ValveInputs_1")]


def fuzz_frames(rng, bus, name):
    spec = CODECS[bus].message(name)
    for i in range(PER_ID):
        length = spec.length if i % 2 else int(rng.integers(0, 9))  # half of them with the right length
        data = bytes(rng.integers(0, 256, length, dtype=np.uint8))
        if spec.is_extended:
            source = int(rng.integers(0, 254))
            if name == "AddressClaimed" and source == 0x81:
                source = 0x82  # a real address conflict is its own test
            arb = j1939.make_id(int(rng.integers(0, 8)), spec.key, source, int(rng.integers(0, 256)))
        else:
            arb = spec.frame_id
        yield can.Message(arbitration_id=arb, data=data, is_extended_id=spec.is_extended)


def test_fuzzed_frames_are_survived_and_write_nothing():
    rng = np.random.default_rng(1234)
    valve = make_valve()
    valve.attach(private_ports())
    before = dict(valve.params.values)
    handled = Counter()
    t = 0.0
    for bus, name in LISTENED:
        for msg in fuzz_frames(rng, bus, name):
            valve.handle_frame(bus, msg)
            handled[name] += 1
            t += 0.001
            valve.tick(round(t, 3))
    rejected = Counter()
    for (kind, _message), n in valve.errors.items():
        rejected[kind] += n
    print(f"fuzzed {sum(handled.values())} frames over {len(LISTENED)} identifiers; rejected by kind: "
          f"{dict(rejected)}")
    assert sum(handled.values()) == PER_ID * len(LISTENED)
    assert rejected["FrameLengthError"] > 0.4 * PER_ID * len(LISTENED) / 2
    assert rejected["ChecksumError"] > 0
    assert valve.params.values == before and valve.params.version == 0
    assert not valve.access.unlocked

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
