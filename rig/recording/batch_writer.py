"""mcap's Writer with a batch path (a tick's messages go into the open chunk in one pass) and a zstd level.

`Writer.add_message` builds a record object and writes it field by field, a
few µs a message; the recorder writes two messages per frame at tens of
thousands of frames a second. `add_messages` packs each record's header with
one struct call, joins the tick's records into one write, and updates the
chunk's message indexes and start/end times and the file's statistics as
`add_message` does; the chunk is finished once it has grown past the chunk
size, as after `add_message`. A chunk is compressed at `ZSTD_LEVEL` rather
than zstandard's default 3 (which mcap's Writer uses): a quarter smaller on
the recorder's JSON for about 6x the compressing time, which the writer
process spends off the nodes' tick. It reaches into the Writer's
name-mangled chunk builder, statistics and chunk indexes, so pyproject keeps
mcap below 2, and the recorder's tests read its files back with the official
reader, checking the chunks' CRCs.
"""

from __future__ import annotations

import struct
import zlib

import zstandard
from mcap.records import Chunk, ChunkIndex, MessageIndex
from mcap.writer import CompressionType, IndexType, Writer

_HEAD = struct.Struct("<BQHIQQ")   # opcode, record length, channel, sequence, log time, publish time
_OP_MESSAGE = 0x05
ZSTD_LEVEL = 9


class BatchWriter(Writer):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._zstd = zstandard.ZstdCompressor(level=ZSTD_LEVEL)

    def add_messages(self, log_time_ns: int, messages: list[tuple[int, int, bytes]]) -> None:
        """Messages (channel, sequence, data) that share one log (and publish) time."""
        if not messages:
            return
        chunk = self._Writer__chunk_builder
        stats = self._Writer__statistics
        if chunk is None:
            for channel, sequence, data in messages:
                self.add_message(channel, log_time_ns, data, log_time_ns, sequence)
            return
        offset = chunk.count
        parts = []
        indices = chunk.message_indices
        counts = stats.channel_message_counts
        pack = _HEAD.pack
        for channel, sequence, data in messages:
            index = indices.get(channel)
            if index is None:
                index = indices[channel] = MessageIndex(channel_id=channel, records=[])
            index.records.append((log_time_ns, offset))
            parts.append(pack(_OP_MESSAGE, 22 + len(data), channel, sequence, log_time_ns, log_time_ns))
            parts.append(data)
            offset += 31 + len(data)
            counts[channel] += 1
        chunk.record_writer.write(b"".join(parts))
        _widen(chunk, chunk.num_messages == 0, log_time_ns)
        chunk.num_messages += len(messages)
        _widen(stats, stats.message_count == 0, log_time_ns)
        stats.message_count += len(messages)
        self._Writer__maybe_finalize_chunk()


    def _Writer__finalize_chunk(self) -> None:   # the Writer's own chunk ending, with the level chosen
        """Compress the open chunk, write it and its message indexes, and index it in the summary."""
        builder = self._Writer__chunk_builder
        if self._Writer__compression is not CompressionType.ZSTD:
            Writer._Writer__finalize_chunk(self)   # no level to choose
            return
        if builder is None or builder.num_messages == 0:
            return
        self._Writer__statistics.chunk_count += 1
        records = builder.end()
        crc = zlib.crc32(records) if self._Writer__enable_crcs else 0
        chunk = Chunk(compression="zstd", data=self._zstd.compress(records), uncompressed_crc=crc,
                      message_start_time=builder.message_start_time, message_end_time=builder.message_end_time,
                      uncompressed_size=len(records))
        out = self._Writer__record_builder
        self._Writer__flush()
        index = ChunkIndex(message_start_time=chunk.message_start_time, message_end_time=chunk.message_end_time,
                           chunk_start_offset=self._Writer__stream.tell(), chunk_length=0, message_index_offsets={},
                           message_index_length=0, compression="zstd", compressed_size=len(chunk.data),
                           uncompressed_size=chunk.uncompressed_size)
        chunk.write(out)
        index.chunk_length = out.count
        self._Writer__flush()
        indexes_at = self._Writer__stream.tell()
        if self._Writer__index_types & IndexType.MESSAGE:
            for channel, message_index in builder.message_indices.items():
                index.message_index_offsets[channel] = indexes_at + out.count
                message_index.write(out)
        index.message_index_length = out.count
        self._Writer__flush()
        self._Writer__chunk_indices.append(index)
        builder.reset()


def _widen(span, empty: bool, log_time_ns: int) -> None:
    """Stretch a chunk's or the statistics' message start and end times over `log_time_ns`."""
    if empty:
        span.message_start_time = span.message_end_time = log_time_ns
    else:
        span.message_start_time = min(span.message_start_time, log_time_ns)
        span.message_end_time = max(span.message_end_time, log_time_ns)
