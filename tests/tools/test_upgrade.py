"""`cranehil recover --upgrade`: a format-1 recording (a JSON message per frame) becomes a format-2 one with
every frame, attachment and metadata key of the original, read back by the official mcap reader and stock
cantools; the readers refuse format 1 naming the upgrade; bad input is refused before anything is written."""

import json
from collections import Counter, defaultdict
from pathlib import Path

import cantools
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from cranehil.cli import main
from cranehil.rig.recording.log_reader import LogError, LogFrames
from tests.refusal import refused
from tests.rig.recording.recorded import raw_frames

FORMAT_1 = Path(__file__).parent / "format-1" / "line-short.mcap"
DBC = Path(__file__).parents[2] / "dbc"


@pytest.fixture(scope="module")
def upgraded(tmp_path_factory):
    target = tmp_path_factory.mktemp("upgrade") / "line-short.mcap"
    assert main(["recover", "--upgrade", str(FORMAT_1), str(target)]) == 0
    return target


def _frame(m):
    return (m.channel, m.timestamp, m.arbitration_id, m.is_extended_id, m.is_remote_frame, m.is_error_frame, m.dlc,
            bytes(m.data))


def _file(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        metadata = {r.name: r.metadata for r in reader.iter_metadata()}
        attachments = {a.name: a.data for a in reader.iter_attachments()}
        topics = Counter(ch.topic for _, ch, _ in reader.iter_messages())
    return metadata, attachments, topics


def test_every_frame_is_kept_with_its_times_and_a_ticks_frames_in_identifier_order(upgraded):
    before = [_frame(m) for m in raw_frames(FORMAT_1, ("/frames", "/foreign"))]
    after = [_frame(m) for m in raw_frames(upgraded, ("/frames", "/foreign"))]
    assert len(before) == len(after) > 7000 and Counter(before) == Counter(after)
    ticks = defaultdict(list)
    for frame in after:
        ticks[frame[:2]].append(frame[2])
    assert all(ids == sorted(ids) for ids in ticks.values()) and max(map(len, ticks.values())) > 1
    assert [_frame(m) for m in LogFrames(upgraded)] == after   # cranehil's reader reads what the layout says


def test_attachments_and_the_runs_metadata_are_kept_and_the_format_named(upgraded):
    old_metadata, old_attachments, _ = _file(FORMAT_1)
    metadata, attachments, topics = _file(upgraded)
    assert attachments == old_attachments and {"crane.dbc", "rig.dbc"} <= attachments.keys()
    assert metadata["cranehil.recording"] == {"format": "2"}
    assert metadata["run"] == {**old_metadata["run"], "upgraded_from": "line-short.mcap",
                               "upgraded_by": "cranehil recover --upgrade (format 1 to 2)"}
    assert int(metadata["cranehil.frames"]["/machine/frames"]) == 2337
    assert topics["/machine/signals"] > 0 and not any(t.startswith("/machine/Aux") for t in topics)


def test_the_signals_are_what_stock_cantools_decodes_from_the_frames(upgraded):
    db = cantools.database.load_file(DBC / "crane.dbc")
    want = Counter()
    for m in raw_frames(FORMAT_1):
        if m.channel == "machine" and not m.is_error_frame:
            try:
                want[db.get_message_by_frame_id(m.arbitration_id).name] += 1
            except KeyError:
                continue
    got = Counter()
    with open(upgraded, "rb") as f:
        for _, _, message in make_reader(f).iter_messages(topics=["/machine/signals"]):
            got.update(json.loads(message.data).keys())
    # a per-sender copy of a message decodes as the message it copies: compare by the copied names' totals
    assert sum(got.values()) == sum(want.values()) > 2000
    assert got["SlewAngle"] == want["SlewAngle"] == 81


def test_the_readers_refuse_format_1_and_name_the_upgrade(capsys, tmp_path):
    with pytest.raises(LogError, match=r"line-short\.mcap: recording format 1 .*recover --upgrade"):
        LogFrames(FORMAT_1)
    err = refused(["export", str(FORMAT_1), "--to", str(tmp_path / "x.csv")], capsys)
    assert "recover --upgrade" in err and not (tmp_path / "x.csv").exists()


def test_an_upgraded_or_cut_short_file_is_refused_and_nothing_is_written(upgraded, tmp_path, capsys):
    again = tmp_path / "again.mcap"
    assert "recording format 2, not 1: nothing to upgrade" in refused(
        ["recover", "--upgrade", str(upgraded), str(again)], capsys)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(FORMAT_1.read_bytes()[:300_000])
    assert "cut short" in refused(["recover", "--upgrade", str(cut), str(again)], capsys)
    assert list(tmp_path.iterdir()) == [cut]


def test_an_existing_target_is_kept_unless_forced(upgraded, tmp_path, capsys):
    target = tmp_path / "out.mcap"
    target.write_bytes(b"a recording of its own")
    assert f"{target}: exists" in refused(["recover", "--upgrade", str(FORMAT_1), str(target)], capsys)
    assert target.read_bytes() == b"a recording of its own"
    assert main(["recover", "--upgrade", str(FORMAT_1), str(target), "--force"]) == 0
    assert len(list(LogFrames(target))) == 7591


def _with_log_and_fault(source: Path, target: Path) -> None:
    """`source` copied record for record (format 1), with a /log line and a /faults message added, as a run with a
    fault and a protocol error wrote them."""
    with open(source, "rb") as f, open(target, "wb") as out:
        reader = make_reader(f)
        writer = Writer(out)
        writer.start()
        ids: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.id not in ids:
                sid = writer.register_schema(schema.name, schema.encoding, schema.data) if schema else 0
                ids[channel.id] = writer.register_channel(channel.topic, channel.message_encoding, sid)
            writer.add_message(ids[channel.id], message.log_time, message.data, message.publish_time)
        log = writer.register_channel("/log", "json", writer.register_schema("cranehil.Log", "jsonschema", b"{}"))
        writer.add_message(log, 1_500_000_000, LOG_LINE, 1_500_000_000)
        faults = writer.register_channel("/faults", "json", writer.register_schema("cranehil.Fault", "jsonschema",
                                                                                  b"{}"))
        writer.add_message(faults, 2_000_000_000, json.dumps(FAULT).encode(), 2_000_000_000)
        f.seek(0)
        for attachment in make_reader(f).iter_attachments():
            writer.add_attachment(attachment.create_time, attachment.log_time, attachment.name,
                                  attachment.media_type, attachment.data)
        f.seek(0)
        for record in make_reader(f).iter_metadata():
            writer.add_metadata(record.name, record.metadata)
        writer.finish()


LOG_LINE = b'{"level":"warning","name":"Recorder","message":"machine: tx refused"}'
FAULT = {"index": 0, "kind": "frame_drop", "target": "AuxValveCommand_3", "start_s": 2.0, "end_s": 3.0,
         "params": {"probability": 1.0}}


def test_a_log_line_and_a_fault_come_across_as_they_were(tmp_path):
    old, new = tmp_path / "old.mcap", tmp_path / "new.mcap"
    _with_log_and_fault(FORMAT_1, old)
    assert main(["recover", "--upgrade", str(old), str(new)]) == 0
    with open(new, "rb") as f:
        got = {ch.topic: (m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages(topics=["/log", "/faults"])}
    assert got["/log"] == (1_500_000_000, LOG_LINE)
    assert json.loads(got["/faults"][1]) == FAULT and got["/faults"][0] == 2_000_000_000
