"""Re-simulation of a recorded run with the current controller, diffed against the recording signal by signal.

Closed loop (the default): the scenario the run recorded is rebuilt (its
crane, start pose, load, seed; the plant and the valves as emulated now), the
recorded operator input (every frame the Operator or the ServiceTool sent) is
played back at its recorded tick, and the current controller closes the loop;
everything the other nodes send is compared with the recording. Open loop
(`sensors`): only the current controller runs, fed with every recorded frame
it did not send itself, and its outputs are compared. Both run lockstep on the
in-process bus with a player node that takes the recording's place, so each
node gets every frame of tick k-1 at tick k exactly as in the run: an unchanged
controller (and plant) reproduces the recording frame for frame. The diff pairs
frames by message, sender and tick; a signal differs when |Δ| exceeds its
tolerance (by default one step of its DBC scaling, in the DBC's unit; the
checksum is left out, it follows the others), and a
frame the recording has and the re-simulation does not (or the other way
round) is counted. The recording's last tick is left out: the recorder takes
that tick's frames at the stop, stamped with it, so it mixes two ticks.
`controller_options` are the controller's keyword
arguments (gains), which is how a changed gain is tried against a stored log.
A log from the rig (or `can_logger`) with one bus is taken as the machine
bus, and its wall-clock time stamps are started at the first tick.
"""

from __future__ import annotations

import inspect
import itertools
import json
import math
import tempfile
from collections import defaultdict
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import can

from cranehil.config import Config
from cranehil.dbc.codec import Codec, bus_codecs
from cranehil.dbc.errors import ProtocolError
from cranehil.gateway.controller_node import ControllerNode
from cranehil.model.crane import CraneSpec, load_crane
from cranehil.model.identified import check_frequency_scale
from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.rig.recording.recorder import RecorderNode
from cranehil.rig.recording.run_file import settle_recording
from cranehil.rig.scenario import CONTROLLER_KEYS, Scenario, controller_table
from cranehil.rig.system.assembly import RunOptions, build_nodes, run_nodes
from cranehil.runtime.clock import TICK_S
from cranehil.runtime.frame import AnyFrame
from cranehil.runtime.node import Node

from .judge import Judgement, judge_recording
from .recorded_run import recorded_scenario

OPERATOR_NODES = ("Operator", "ServiceTool")
MODES = ("plant", "sensors")


class ResimError(ValueError):
    """A recording or an option that re-simulation cannot use, with the reason."""


def controller_options(assignments: list[str]) -> dict[str, float | bool]:
    """`kp_per_s=2.0`-style assignments, checked against the controller's keyword arguments; the gains, the
    acceleration cap and `flow_sharing` by the rules of a scenario's `[controller]` table (`controller_table`), the
    frequency scale by an identified model's."""
    known = [p.name for p in inspect.signature(ControllerNode.__init__).parameters.values()
             if p.kind is inspect.Parameter.KEYWORD_ONLY]
    options: dict[str, float | bool] = {}
    for text in assignments:
        key, sep, value = text.partition("=")
        if not sep or key not in known:
            raise ResimError(f"controller option {text!r}: expected KEY=VALUE with KEY one of {', '.join(known)}")
        options[key] = _option_value(text, key, value)
    table = {k: v for k, v in options.items() if k in (*CONTROLLER_KEYS, "flow_sharing")}
    controller_table(Config(table, "--controller", "controller"))
    if "frequency_scale" in options:
        check_frequency_scale(options["frequency_scale"], "--controller frequency_scale")
    return options


def _option_value(text: str, key: str, value: str) -> float | bool:
    """A controller option's value: true or false for `flow_sharing`, a number for the others."""
    if key == "flow_sharing":
        if value not in ("true", "false"):
            raise ResimError(f"controller option {text!r}: flow_sharing is true or false")
        return value == "true"
    try:
        return float(value)
    except ValueError:
        raise ResimError(f"controller option {text!r}: {value!r} is not a number") from None


class FramePlayer(Node):
    """Plays recorded frames at the tick they were sent and keeps every frame the other nodes send.

    A lockstep recording stamps each frame with the tick it was received, one
    after the tick it was sent; the player sends it `lead_s` before its stamp,
    and stamps what it receives the same way, so both sides of the diff agree.
    """

    period_s = TICK_S

    def __init__(self, codecs: dict[str, Codec], frames: Iterator[can.Message], lead_s: float = TICK_S):
        super().__init__("Operator", codecs)   # it takes the operator's place in the lockstep
        self._frames = frames
        self._next: can.Message | None = next(frames, None)
        self.lead_s = lead_s
        self.captured: list[Stamped] = []

    def hears(self, bus: str, is_extended: bool, arbitration_id: int) -> bool:
        return bus == "machine"

    def handle_frame(self, bus: str, msg: AnyFrame) -> None:
        if bus == "machine":
            self.captured.append((self.now, msg))

    def step(self, now: float) -> None:
        while self._next is not None and self._next.timestamp - self.lead_s <= now + TICK_S / 2:
            self.send_frame("machine", self._next)
            self._next = next(self._frames, None)

    def exhaust(self) -> None:
        """Read the recording to its end (frames after the last tick) without playing it."""
        for _ in self._frames:
            pass


@dataclass(frozen=True)
class SignalDiff:
    message: str
    source: int | None
    signal: str
    compared: int
    max_abs: float
    at_s: float
    tolerance: float
    rms: float = 0.0   # RMS of the difference over the ticks compared (in the DBC's unit)

    @property
    def exceeded(self) -> bool:
        return self.max_abs > self.tolerance


@dataclass(frozen=True)
class FrameCount:
    message: str
    source: int | None
    recorded: int
    resimulated: int


@dataclass
class ResimResult:
    mode: str
    duration_s: float
    signals: list[SignalDiff] = field(default_factory=list)
    counts: list[FrameCount] = field(default_factory=list)   # only the messages whose counts differ
    changed: dict[str, tuple[float | bool, float | bool]] = field(default_factory=dict)   # option: (old, new)
    recorded: Judgement | None = None      # the scenario's metrics and verdicts, of the recording ...
    resimulated: Judgement | None = None   # ... and of the re-simulation (plant mode only: it has the truth)
    bounds: dict[str, float] = field(default_factory=dict)   # the scenario's, that both are judged by

    @property
    def passed(self) -> bool:
        return not self.counts and not any(d.exceeded for d in self.signals)


Stamped = tuple[float, AnyFrame]   # (receive time s, frame)


def _by_tick(frames: list[Stamped], codec: Codec) -> dict[tuple[str, int | None], dict[int, dict[str, float]]]:
    out: dict[tuple[str, int | None], dict[int, dict[str, float]]] = defaultdict(dict)
    for t, msg in frames:
        try:
            d = codec.decode_message(msg)
        except ProtocolError:
            continue   # not ours to compare: unknown or malformed in both runs alike
        out[(d.name, d.source)][round(t / TICK_S)] = d.values
    return out


def diff_frames(recorded: list[Stamped], resimulated: list[Stamped], codec: Codec,
                tolerances: dict[str, float] | None = None, steps: float = 1.0,
                ) -> tuple[list[SignalDiff], list[FrameCount]]:
    """Signal-by-signal differences over the ticks both have, and the messages whose frame counts differ.

    `tolerances` by signal name or `Message.Signal`; otherwise `steps` steps of the signal's DBC scaling.
    """
    tolerances = tolerances or {}
    rec, sim = _by_tick(recorded, codec), _by_tick(resimulated, codec)
    signals, counts = [], []
    for key in sorted(rec.keys() | sim.keys(), key=lambda k: (k[0], k[1] if k[1] is not None else -1)):
        name, source = key
        a, b = rec.get(key, {}), sim.get(key, {})
        if len(a) != len(b) or a.keys() != b.keys():
            counts.append(FrameCount(name, source, len(a), len(b)))
        ticks = sorted(a.keys() & b.keys())
        if not ticks:
            continue
        for sig in codec.message(name).signals:
            if sig.name == "Checksum":   # follows the other signals, whose differences are what counts
                continue
            tol = tolerances.get(f"{name}.{sig.name}", tolerances.get(sig.name, abs(sig.scale) * steps * 1.0001))
            worst, at, squares, n = 0.0, ticks[0], 0.0, 0
            for t in ticks:
                x, y = a[t].get(sig.name), b[t].get(sig.name)
                if x is None or y is None:   # a multiplexed signal absent in this frame
                    continue
                d = abs(x - y) if not (math.isnan(x) and math.isnan(y)) else 0.0
                squares, n = squares + d * d, n + 1
                if d > worst or math.isnan(d):
                    worst, at = d, t
            signals.append(SignalDiff(name, source, sig.name, len(ticks), worst, at * TICK_S, tol,
                                      math.sqrt(squares / n) if n else 0.0))
    return signals, counts


def resimulate(path: str | Path, mode: str = "plant", options: dict[str, float | bool] | None = None,
               tolerances: dict[str, float] | None = None, steps: float = 1.0, crane: str | None = None,
               progress: Callable[[int], object] | None = None, out: Path | None = None,
               plant: CraneSpec | None = None) -> ResimResult:
    """Re-run the recording at `path` with the current code; `mode` is "plant" or "sensors". In plant mode the
    re-simulated run is recorded (to `out`, else to a file removed afterwards) and both it and the recording
    are judged by the scenario (`judge_recording`): its metrics and verdicts side by side; `plant` is a crane
    file to build the plant from exactly (a fitted one: no spread, no recorded deviations), the valves and the
    controller keeping the recording's data sheet."""
    if mode not in MODES:
        raise ResimError(f"mode must be one of {', '.join(MODES)}, not {mode!r}")
    log = LogFrames(path, foreign=False)   # the rig's frames: foreign ones are no node's to reproduce
    buses = set(log.topics.values())
    if "machine" not in buses and len(buses) != 1:
        raise ResimError(f"{path}: no machine bus, and more than one bus to choose from ({', '.join(sorted(buses))})")
    log.selection = FrameFilter(buses={"machine"} if "machine" in buses else buses)
    # a log from the rig carries wall-clock time stamps: the re-simulation starts them at its first tick
    offset_s = log.start_ns / 1e9 - TICK_S if log.start_ns > 86400e9 else 0.0
    codecs = bus_codecs()
    scenario = recorded_scenario(path)
    result = ResimResult(mode, (log.end_ns - log.start_ns) / 1e9, changed=_changed(scenario, options or {}))
    with tempfile.TemporaryDirectory(prefix="cranehil-resim-") as scratch:
        target = out or Path(scratch) / "resimulated.mcap"
        nodes, played, compared = _nodes(mode, path, scenario, codecs, options or {}, crane, target, plant)
        _run(log, nodes, result, played, compared, offset_s, tolerances, steps, progress)
        recorder = next((n for n in nodes if isinstance(n, RecorderNode)), None)
        if recorder is not None:
            settle_recording(target, recorder, finished=True)
            if recorder.error is not None:
                raise recorder.error
            result.bounds = dict(scenario.bounds)
            result.recorded = judge_recording(Path(path), scenario)
            result.resimulated = judge_recording(target, scenario)
    return result


def _changed(scenario: Scenario | None, options: dict[str, float | bool]) -> dict[str, tuple]:
    """Each controller option tried: (the value the recorded run had, the new one)."""
    defaults = {p.name: p.default for p in inspect.signature(ControllerNode.__init__).parameters.values()
                if p.kind is inspect.Parameter.KEYWORD_ONLY}
    recorded = scenario.controller if scenario is not None else {}
    return {key: (recorded.get(key, defaults[key]), value) for key, value in options.items()}


def _run(log: LogFrames, nodes: list[Node], result: ResimResult, played: set[int] | None,
         compared: Callable[[int | None], bool], offset_s: float, tolerances: dict[str, float] | None,
         steps: float, progress: Callable[[int], object] | None) -> None:
    """Play the recording into `nodes` and diff what they send against it, into `result`."""
    machine = bus_codecs()["machine"]
    recorded: list[Stamped] = []

    def playback() -> Iterator[can.Message]:
        for msg in log:
            msg.timestamp -= offset_s
            sa = _source(msg)
            if compared(sa):
                recorded.append((msg.timestamp, msg))
            elif played is None or sa in played:
                yield msg

    player = FramePlayer(bus_codecs(), playback())
    nodes.append(player)
    counter = itertools.count(1)

    def tick() -> bool:
        if progress and next(counter) % 100 == 0:
            progress(100)
        return False

    buses = RunOptions("virtual:cranehil-resim-machine", "virtual:cranehil-resim-rig")
    run_nodes(nodes, result.duration_s, buses, tick)
    player.exhaust()   # the recording's tail after the last tick: its compared frames still count
    resim = [(t, m) for t, m in player.captured if compared(_source(m))]
    # the recorder takes the last tick's frames at the stop, stamped with that tick: it mixes two ticks
    end = log.end_ns / 1e9 - offset_s - TICK_S / 2
    result.signals, result.counts = diff_frames([f for f in recorded if f[0] < end], [f for f in resim if f[0] < end],
                                                machine, tolerances, steps)


def _source(msg: AnyFrame) -> int | None:
    return msg.arbitration_id & 0xFF if msg.is_extended_id else None


def _nodes(mode: str, path: str | Path, scenario: Scenario | None, codecs: dict[str, Codec],
           options: dict[str, float | bool], crane: str | None, out: Path, plant: CraneSpec | None = None,
           ) -> tuple[list[Node], set[int] | None, Callable[[int | None], bool]]:
    """The nodes a mode runs (plant mode: with a recorder writing `out`, its plant built from `plant` exactly
    where given), the senders whose frames are played (None: all not compared), and which are compared."""
    addresses = codecs["machine"].node_addresses
    if mode == "plant":
        if scenario is None:
            raise ResimError(f"{path}: no scenario attached, so no plant to rebuild; use the sensors mode")
        played = {addresses[n] for n in OPERATOR_NODES}
        metadata = {"resimulated_from": Path(path).name, "resim_controller": json.dumps(options),
                    **({"resim_plant": plant.file_name} if plant is not None else {})}
        nodes, _, _ = build_nodes(scenario, codecs, out, controller_options=options, writer_process=False,
                                  metadata=metadata, plant_crane=plant)
        return [n for n in nodes if n.name != "Operator"], played, lambda sa: sa not in played
    spec = scenario.crane if scenario is not None else load_crane(crane or "hmf680")
    controller = addresses["Controller"]
    return [ControllerNode(spec, codecs, **options)], None, lambda sa: sa == controller
