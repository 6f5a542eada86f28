"""The raw frames of a recording, streamed with filters, for the tools that read logs.

Any cranehil MCAP (or one written by `can_logger -f x.mcap`) of recording
format 2 has one raw-frame channel per bus; `LogFrames` yields them in
file order (time order for the recorder's and the plugin's files) as
`can.Message`s whose channel is the bus name, without loading the file,
filtered by bus, time window (s from the first frame, on each frame's log
time) and message name (through the DBC). Bad input fails with the file
named: not there, not MCAP, cut short (then `cranehil recover` first), of
format 1 (then `cranehil recover --upgrade` once) or a newer one; malformed
frames inside are left out with a warning.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import can
import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader

from cranehil.dbc.codec import Codec, bus_codecs
from cranehil.dbc.errors import ProtocolError
from cranehil.rig.recording.frame_batch import BRS, ESI, FD
from cranehil.rig.recording.raw_channels import frame_count, raw_topics, unreadable_format

log = logging.getLogger(__name__)
T = TypeVar("T")
_END = object()
BATCH_FRAMES = 4096   # frames made messages a batch at a time: the first comes soon, numpy pays per batch


class LogError(ValueError):
    """A log that cannot be read, with the file named."""


@dataclass
class FrameFilter:
    buses: set[str] | None = None
    start_s: float | None = None
    end_s: float | None = None
    messages: set[str] | None = None

    def wants_message(self, codec: Codec | None, msg: can.Message) -> bool:
        if self.messages is None:
            return True
        if codec is None:
            return False
        try:
            name = codec.lookup(msg.arbitration_id, msg.is_extended_id).name
        except ProtocolError:
            return False
        return name in self.messages


class LogFrames:
    def __init__(self, path: str | Path, selection: FrameFilter | None = None, *, foreign: bool = True,
                 heard: bool = False):
        """The recording's raw frames, the foreign ones (`/BUS/foreign`) among them unless `foreign` is False
        (a re-simulation takes only the rig's), stamped with the bus's time stamp or, with `heard`, the log time:
        when the recorder heard each (s, on the run's clock in a rig recording)."""
        self.path = Path(path)
        self.heard = heard
        self.selection = selection or FrameFilter()
        if not self.path.exists():
            raise LogError(f"{self.path}: no such file")
        self.codecs = bus_codecs()
        with open(self.path, "rb") as f:
            try:
                reader = make_reader(f)
                summary = reader.get_summary()
                metadata = {r.name: r.metadata for r in reader.iter_metadata()} if summary is not None else {}
            except (McapError, ValueError, OSError) as exc:
                raise LogError(f"{self.path}: not a readable MCAP file ({exc}); if the recording was cut short, "
                               "`cranehil recover` makes it whole") from None
        if summary is None:
            raise LogError(f"{self.path}: no summary, the recording was cut short (run `cranehil recover` first)")
        unreadable = unreadable_format(summary, metadata)
        if unreadable is not None:
            raise LogError(f"{self.path}: {unreadable}")
        self.summary = summary
        self.metadata = metadata
        self.topics = raw_topics(summary, foreign)
        if not self.topics:
            raise LogError(f"{self.path}: no raw-frame channels (/<bus>/frames) in this MCAP file")
        self.frame_count = frame_count(summary, metadata, self.topics)   # None: unknown (a recovered file)
        self.start_ns = summary.statistics.message_start_time if summary.statistics else 0
        self.end_ns = summary.statistics.message_end_time if summary.statistics else 0
        unknown = (self.selection.buses or set()) - set(self.topics.values())
        if unknown:
            raise LogError(f"{self.path}: no bus {', '.join(sorted(unknown))} in this log "
                           f"(buses: {', '.join(sorted(self.topics.values()))})")

    def __iter__(self) -> Iterator[can.Message]:
        """The frames in file order (time order for the recorder's files and the plugin's), read as columns
        (`frame_columns`) and made `can.Message`s as they are yielded."""
        from cranehil.rig.recording.frame_columns import FrameReader  # numba: only for reading frames

        sel = self.selection
        window = (None if sel.start_s is None else self.start_ns + round(sel.start_s * 1e9),
                  None if sel.end_s is None else self.start_ns + round(sel.end_s * 1e9))
        reader = FrameReader(self.path, sel.buses, log=self, window_ns=window)
        for cols in _read_ahead(reader.batches(BATCH_FRAMES)):
            keep = np.ones(len(cols), bool)
            if window[0] is not None:
                keep &= cols.log_time_ns >= window[0]
            if window[1] is not None:
                keep &= cols.log_time_ns <= window[1]
            if sel.messages is not None:
                keep &= self._wanted_messages(cols, reader.buses)
            yield from _messages(cols, np.flatnonzero(keep), reader.buses, self.heard)
        if reader.bad:
            log.warning("%s: %d malformed frame(s) or frame batch(es) left out", self.path, reader.bad)

    def _wanted_messages(self, cols, buses: list[str]) -> np.ndarray:
        """Which frames carry a message of the selection, looked up once per identifier."""
        keep = np.zeros(len(cols), bool)
        for i, bus in enumerate(buses):
            on_bus = cols.bus == i
            ids = zip(cols.arbitration_id[on_bus].tolist(), cols.extended[on_bus].tolist(), strict=True)
            for ident, ext in set(ids):
                if self.selection.wants_message(self.codecs.get(bus), can.Message(arbitration_id=ident,
                                                                                  is_extended_id=ext)):
                    keep |= on_bus & (cols.arbitration_id == ident) & (cols.extended == ext)
        return keep


def _read_ahead(batches: Iterable[T], depth: int = 2) -> Iterator[T]:
    """`batches` taken by a thread up to `depth` ahead of the caller: zstd and the compiled scan let go of the
    GIL, so the next chunks are read while this one's frames are used (a replay's frames do not wait on the
    file). An error in the thread comes out here; a caller that stops early stops the thread."""
    ahead: queue.Queue = queue.Queue(depth)
    stop = threading.Event()

    def put(item: object) -> None:
        while not stop.is_set():
            try:
                ahead.put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    def read() -> None:
        try:
            for item in batches:
                put(item)
                if stop.is_set():
                    return
            put(_END)
        except BaseException as exc:
            put(exc)

    threading.Thread(target=read, name="cranehil-log-read-ahead", daemon=True).start()
    try:
        while (item := ahead.get()) is not _END:
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        stop.set()


def _messages(cols, rows: np.ndarray, buses: list[str], heard: bool = False) -> Iterator[can.Message]:
    data = cols.data[rows]
    stamps = cols.log_time_ns[rows] / 1e9 if heard else cols.timestamp_s[rows]
    for k, (bus, t, ident, ext, remote, error, dlc, fd) in enumerate(zip(
            cols.bus[rows].tolist(), stamps.tolist(), cols.arbitration_id[rows].tolist(),
            cols.extended[rows].tolist(), cols.remote[rows].tolist(), cols.error[rows].tolist(),
            cols.dlc[rows].tolist(), cols.fd_flags[rows].tolist(), strict=True)):
        yield can.Message(timestamp=t, arbitration_id=ident, is_extended_id=ext, is_remote_frame=remote,
                          is_error_frame=error, dlc=dlc, data=b"" if remote else data[k, :dlc].tobytes(),
                          is_fd=bool(fd & FD), bitrate_switch=bool(fd & BRS), error_state_indicator=bool(fd & ESI),
                          channel=buses[bus])
