"""The MCAP recording: valid JSON on every decoded channel, which agrees with the raw frames; schemas from the DBC."""

import json
import re
from collections import Counter

import cantools
from mcap.reader import make_reader

from cranehil.dbc import MACHINE_DBC, RIG_DBC
from cranehil.dbc.codec import bus_codecs
from cranehil.rig.scenario import load_scenario
from cranehil.rig.system.assembly import RunOptions, run_scenario
from tests.rig.recording.recorded import format_2 as raw_frames_of
from tests.rig.system.test_rectangle_run import SHORT


def _norm(values):
    return json.dumps({k: round(float(v), 9) for k, v in values.items()}, sort_keys=True)


def test_decoded_channels_match_raw_frames_decoded_by_cantools(tmp_path):
    result = run_scenario(load_scenario("rectangle", SHORT), RunOptions(out=tmp_path / "r.mcap"))
    codecs = bus_codecs()
    dbs = {"machine": cantools.database.load_file(str(MACHINE_DBC)), "rig": cantools.database.load_file(str(RIG_DBC))}
    raw_count, decoded = Counter(), {}
    expected = Counter()
    with open(result["mcap"], "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            bus, name = channel.topic.strip("/").split("/")
            if name == "frames":
                for frame in raw_frames_of(message.data, bus, message.log_time):
                    raw_count[bus] += 1
                    spec = codecs[bus].lookup(frame.arbitration_id, frame.is_extended_id)
                    values = dbs[bus].decode_message(spec.frame_id, frame.data, decode_choices=False)
                    expected[(bus, spec.name, message.log_time, _norm(values))] += 1
            elif name == "signals":
                assert not re.search(rb"\.\d{12}", message.data), message.data   # at the signal's resolution
                members = json.loads(schema.data)["properties"]
                for member, payload in json.loads(message.data).items():
                    assert set(members[member]["properties"]) == {"source", *payload}
                    values = {k: v for k, v in payload.items() if k != "source"}
                    decoded[(bus, member, message.log_time, _norm(values))] = 1
    assert dict(raw_count) == result["frames"]
    mismatched = [k for k in expected if k not in decoded]
    assert not mismatched, mismatched[:3]
    assert sum(expected.values()) == sum(raw_count.values())
