"""The machine bus of a log as time series, the only input of a fit: what a real crane's bus carries.

A cranehil MCAP gives its machine-bus frames only (never its rig bus, where the plant's truth travels),
decoded with the DBC it attached; any other log python-can reads (candump, BLF, ASC, ...) is taken as the
machine bus and decoded with cranehil's crane.dbc. Each message becomes columns of log time (s from the first
frame) and its signals, sorted by time; frames the DBC rejects (a bad checksum, a length or a range) are left
out and counted, as a real log's corrupt frames are.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np

from cranehil.dbc.codec import Codec, machine_codec
from cranehil.rig.recording.frame_batch import MAX_DATA
from cranehil.rig.recording.frame_columns import FrameColumns, FrameReader
from cranehil.rig.recording.log_reader import LogError
from cranehil.rig.recording.signal_columns import SignalColumns

BATCH = 1 << 16   # python-can frames made columns a batch at a time


@dataclass
class BusLog:
    """Per message name: "t" (s from the log's first frame) and a column per signal."""

    path: Path
    series: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    rejected: int = 0
    duration_s: float = 0.0

    def signal(self, message: str, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) of one signal; empty arrays where the log never carried it."""
        s = self.series.get(message)
        if s is None or name not in s:
            return np.zeros(0), np.zeros(0)
        keep = np.isfinite(s[name])
        return s["t"][keep], s[name][keep]


def read_bus_log(path: str | Path) -> BusLog:
    """The machine bus of `path` (MCAP or a python-can log); a file neither reads is refused with its name."""
    path = Path(path)
    if path.suffix.lower() == ".mcap":
        reader = FrameReader(path, {"machine"})
        if "machine" not in reader.buses:
            raise LogError(f"{path}: no machine-bus frames in this recording")
        batches, codec = reader.batches(), reader.log.codecs["machine"]
    else:
        batches, codec = _python_can_batches(path), machine_codec()
    return _decoded(path, batches, codec)


def _decoded(path: Path, batches, codec: Codec) -> BusLog:
    decoder = SignalColumns(codec)
    parts: dict[str, list[dict[str, np.ndarray]]] = defaultdict(list)
    start, end = None, None
    for batch in batches:
        if not len(batch):
            continue
        t = batch.log_time_ns
        start = int(t.min()) if start is None else min(start, int(t.min()))
        end = int(t.max()) if end is None else max(end, int(t.max()))
        for message in decoder.decode(batch):
            parts[message.name].append({"t": message.t, **message.signals})
    if start is None:
        raise LogError(f"{path}: no frames")
    needed = [n for n in parts if n.startswith(("AuxValveCommand_", "ValveStatus_"))]
    if not needed:
        raise LogError(f"{path}: no valve commands or valve status on it (AuxValveCommand_*, ValveStatus_*): not a "
                       "log of this crane's machine bus")
    log = BusLog(path, rejected=sum(decoder.rejected.values()), duration_s=(end - start) * 1e-9)
    for name, chunks in parts.items():
        columns = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
        order = np.argsort(columns["t"], kind="stable")
        log.series[name] = {k: v[order] - (start * 1e-9 if k == "t" else 0.0) for k, v in columns.items()}
    return log


def _python_can_batches(path: Path):
    try:
        reader = can.LogReader(path)
        pending: list[can.Message] = []
        for msg in reader:
            pending.append(msg)
            if len(pending) >= BATCH:
                yield _columns(pending)
                pending = []
        if pending:
            yield _columns(pending)
    except Exception as exc:   # python-can's readers raise their own kinds (BLFParseError, ValueError, ...)
        raise LogError(f"{path}: not a CAN log python-can reads ({type(exc).__name__}: {exc})") from None


def _columns(messages: list[can.Message]) -> FrameColumns:
    """python-can messages as the recorder's frame columns (one bus, the machine's)."""
    n = len(messages)
    data = np.zeros((n, MAX_DATA), np.uint8)
    for i, m in enumerate(messages):
        data[i, :len(m.data)] = bytearray(m.data)
    stamps = np.array([m.timestamp for m in messages])
    return FrameColumns(np.zeros(n, np.int8), np.round(stamps * 1e9).astype(np.int64), stamps,
                        np.array([m.arbitration_id for m in messages], np.int64),
                        np.array([m.is_extended_id for m in messages], bool),
                        np.array([m.is_error_frame for m in messages], bool),
                        np.array([m.is_remote_frame for m in messages], bool),
                        np.array([m.dlc if not m.is_fd else len(m.data) for m in messages], np.int16),
                        np.zeros(n, np.uint8), data)
