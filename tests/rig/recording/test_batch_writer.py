"""The batch path writes what mcap's own add_message writes, and the official reader reads it back."""

import io
import json

import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk, MessageIndex
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from cranehil.rig.recording.batch_writer import BatchWriter


def _messages(n=3000):
    """(log time ns, channel index, sequence, data): ten messages a tick on two channels."""
    return [(1_000_000 * (k // 10), k % 2, k // 2, json.dumps({"k": k, "pad": "x" * (k % 37)}).encode())
            for k in range(n)]


def _write(cls, batched: bool, compression=CompressionType.ZSTD, chunk_size=4096) -> bytes:
    out = io.BytesIO()
    w = cls(out, chunk_size=chunk_size, compression=compression)
    w.start(profile="", library="test")
    sid = w.register_schema("s", "jsonschema", b"{}")
    channels = [w.register_channel(f"/c{i}", "json", sid) for i in range(2)]
    ticks: dict[int, list] = {}
    for t, c, seq, data in _messages():
        ticks.setdefault(t, []).append((channels[c], seq, data))
    for t, group in ticks.items():
        if batched:
            w.add_messages(t, group)
        elif cls is BatchWriter:
            for message in group:
                w.add_messages(t, [message])
        else:
            for channel, seq, data in group:
                w.add_message(channel, t, data, t, seq)
    w.finish()
    return out.getvalue()


def _records(data: bytes) -> list:
    """The file's records with every chunk decompressed: what it holds, whatever the compression level."""
    out = []
    for record in StreamReader(io.BytesIO(data), emit_chunks=True).records:
        if isinstance(record, Chunk):
            out.append(zstandard.ZstdDecompressor().decompress(record.data, max_output_size=record.uncompressed_size))
        elif type(record).__name__ not in ("ChunkIndex", "SummaryOffset", "Footer", "DataEnd"):   # file offsets
            out.append(record)
    return out


def _compressed(data: bytes) -> int:
    return sum(c.compressed_size for c in make_reader(io.BytesIO(data)).get_summary().chunk_indexes)


def test_one_message_at_a_time_gives_what_mcaps_writer_gives_smaller():
    assert _write(BatchWriter, False, CompressionType.NONE) == _write(Writer, False, CompressionType.NONE)
    ours, theirs = _write(BatchWriter, batched=False), _write(Writer, batched=False)
    assert _records(ours) == _records(theirs)
    ours, theirs = _write(BatchWriter, False, chunk_size=1 << 18), _write(Writer, False, chunk_size=1 << 18)
    assert _records(ours) == _records(theirs)
    assert _compressed(ours) < 0.9 * _compressed(theirs)   # zstd level 9 on chunks of the recorder's size, not 3


def test_batches_read_back_in_order_with_statistics_and_message_indexes():
    data = _write(BatchWriter, batched=True)
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    got = [(m.log_time, ch.topic, m.sequence, m.data) for _, ch, m in reader.iter_messages(log_time_order=False)]
    want = [(t, f"/c{c}", seq, d) for t, c, seq, d in _messages()]
    assert got == want
    stats = reader.get_summary().statistics
    assert stats.message_count == len(want) and sorted(stats.channel_message_counts.values()) == [1500, 1500]
    assert (stats.message_start_time, stats.message_end_time) == (0, want[-1][0])
    # every message index entry points at a message of its channel and time in the chunk before it
    chunks, checked = [], 0
    for record in StreamReader(io.BytesIO(data), emit_chunks=True).records:
        if isinstance(record, Chunk):
            chunks.append(zstandard.ZstdDecompressor().decompress(record.data,
                                                                  max_output_size=record.uncompressed_size))
        elif isinstance(record, MessageIndex):
            for log_time, offset in record.records:
                body = chunks[-1][offset:]
                assert body[0] == 0x05 and int.from_bytes(body[9:11], "little") == record.channel_id
                assert int.from_bytes(body[15:23], "little") == log_time
                checked += 1
    assert len(chunks) > 5 and checked == len(want)
