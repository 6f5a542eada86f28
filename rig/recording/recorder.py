"""The recorder node: every frame of both buses, decoded, into one MCAP file.

The node collects what it hears (and what it sends) as `recording.Entry`
tuples and hands them over once a tick to the `Recording`, which a forked
writer process (`writer_process`) writes off the nodes' tick where the
platform can fork, and this process otherwise. Frames that are not the
rig's (`Codec.is_own`: another ECU or a tester on a shared bus) go to a raw
channel of their own, `/BUS/foreign`. The lockstep clock's frames
(Tick, TickAck_*) are not recorded: they exist only where nodes run in other
processes, and leaving them out makes a run record the same in any layout.
The driver's error frames are recorded on the bus's raw channel (and read on
`/log`); frames that an interface refused to send are marked on `/log`.
Frames are logged at the time the recorder received them (in lockstep: the
simulated time of the tick after the one they were sent in; its own frames at
the tick it sent them); so a lockstep run gives the same file in any process
layout. A chunk is finished at least once a second, so a killed recorder
loses about a second at most; a full disk stops the recording with a clear
error (`error`) and keeps what was written.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO

from cranehil.dbc.codec import Codec
from cranehil.runtime.frame import AnyFrame
from cranehil.runtime.node import Node

from .mcap_layout import BUS_ORDER, Attachment, Entry, Recording, RecordingError, foreign_bus
from .writer_process import RecordingProcess, can_fork

FLUSH_EVERY_S = 1.0  # finish a chunk at least this often, so a killed recorder loses at most about a second


class RecorderNode(Node):
    period_s = 0.01

    def __init__(self, codecs: dict[str, Codec], output: str | Path | BinaryIO, *,
                 attachments: list[Attachment], metadata: dict[str, str], sim_time: bool = True,
                 background: bool = True, faults: list[dict] | None = None):
        """Records to a file path or an open binary stream; with `background` (and a path, on a platform that
        forks) a writer process does the writing, at a lower priority in a real-time run (not `sim_time`)."""
        super().__init__("Recorder", codecs)
        path = output if isinstance(output, str | Path) else None
        name = str(path) if path else "recording"
        stream = open(output, "wb") if path else output  # noqa: SIM115 - the recording closes it

        def make() -> Recording:
            return Recording(codecs, stream, name=name, attachments=attachments, metadata=metadata,
                             sim_time=sim_time, close_stream=path is not None, faults=faults)

        if background and path is not None and can_fork():
            self._recording: Recording | RecordingProcess = RecordingProcess(make, name, niced=not sim_time)
            stream.close()  # the writer has its own copy of the file
        else:
            self._recording = make()
        self._clock_ids = {(bus, spec.frame_id) for bus, codec in codecs.items() for spec in codec.messages.values()
                           if not spec.is_extended and (spec.name == "Tick" or spec.name.startswith("TickAck_"))}
        self._batch: list[Entry] = []
        self._arrival = 0
        self._refused = dict.fromkeys(codecs, 0)   # frames this process's interfaces refused, as last noted
        self.frames = {bus: 0 for bus in codecs}   # the rig's frames
        self.foreign = {bus: 0 for bus in codecs}  # frames from outside the rig
        self._last_flush = 0.0

    @property
    def error(self) -> RecordingError | None:
        """Why the recording stopped (a full disk, a write error), or None while it is going."""
        return self._recording.poll()

    def hears(self, bus: str, is_extended: bool, arbitration_id: int) -> bool:
        return is_extended or (bus, arbitration_id) not in self._clock_ids

    def handle_frame(self, bus: str, msg: AnyFrame) -> None:
        self._record(bus, (msg,))

    def drain(self, bus: str, limit: int | None = None) -> int:
        """Record up to `limit` frames waiting in the inbox (all when None) in one pass: the recorder hears every
        frame of the run, and a method call per frame costs it more than the recording does."""
        frames = self._from_inbox(bus, limit)
        if frames:
            self._record(bus, frames)
        return len(frames)

    def _record(self, bus: str, frames: Iterable[AnyFrame]) -> None:
        is_own, hears, foreign = self.codecs[bus].is_own, self.hears, foreign_bus(bus)
        time_ns = round(self.now * 1e9)
        own_order, foreign_order = BUS_ORDER.get(bus, 9), BUS_ORDER.get(foreign, 9)
        append = self._batch.append
        for msg in frames:
            ident, ext = msg.arbitration_id, msg.is_extended_id
            if not hears(bus, ext, ident):
                continue
            self._arrival += 1
            if is_own(ident, ext) or msg.is_error_frame:   # an error frame is the bus's own news
                self.frames[bus] += 1
                order, name = own_order, bus
            else:   # another ECU's, a tester's: recorded, marked as not the rig's
                self.foreign[bus] += 1
                order, name = foreign_order, foreign
            append((time_ns, order, ident, self._arrival, name, ext, msg.is_remote_frame, msg.is_error_frame, msg.dlc,
                    bytes(msg.data), msg.timestamp))

    def on_sent(self, bus: str, msg: AnyFrame) -> None:
        self.handle_frame(bus, msg)

    def step(self, now: float) -> None:
        batch, self._batch = self._batch, []
        if batch:
            self._recording.write(batch, now)
        self._note_refused(now)
        if now - self._last_flush >= FLUSH_EVERY_S:
            self._recording.flush(now)
            self._last_flush = now

    def _note_refused(self, now: float) -> None:
        """Mark on /log the frames that this process's nodes sent and the interface refused (a full transmit
        queue, bus-off): they were never on the bus, so no raw channel has them."""
        for bus, port in self.ports.items():
            if port.tx_errors != self._refused[bus]:
                lost, self._refused[bus] = port.tx_errors - self._refused[bus], port.tx_errors
                self._recording.note(f"{bus}: {lost} frames refused by the interface and never sent "
                                     f"({port.tx_errors} so far): transmit queue full or bus-off", round(now * 1e9))

    def close(self) -> None:
        if self._batch:
            self._recording.write(self._batch, self.now)
            self._batch = []
        self._recording.close()
