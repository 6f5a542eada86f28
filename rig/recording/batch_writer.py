"""mcap's Writer with a batch path: a tick's messages go into the open chunk in one pass.

`Writer.add_message` builds a record object and writes it field by field, a
few µs a message; the recorder writes two messages per frame at tens of
thousands of frames a second. `add_messages` packs each record's header with
one struct call, joins the tick's records into one write, and updates the
chunk's message indexes and start/end times and the file's statistics as
`add_message` does; the chunk is finished once it has grown past the chunk
size, as after `add_message`. It reaches into the Writer's name-mangled chunk
builder and statistics, so pyproject keeps mcap below 2, and the recorder's
tests read its files back with the official reader.
"""

from __future__ import annotations

import struct

from mcap.records import MessageIndex
from mcap.writer import Writer

_HEAD = struct.Struct("<BQHIQQ")   # opcode, record length, channel, sequence, log time, publish time
_OP_MESSAGE = 0x05


class BatchWriter(Writer):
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


def _widen(span, empty: bool, log_time_ns: int) -> None:
    """Stretch a chunk's or the statistics' message start and end times over `log_time_ns`."""
    if empty:
        span.message_start_time = span.message_end_time = log_time_ns
    else:
        span.message_start_time = min(span.message_start_time, log_time_ns)
        span.message_end_time = max(span.message_end_time, log_time_ns)
