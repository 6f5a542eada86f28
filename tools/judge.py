"""A recording judged after the fact: a scenario's `[bounds]` and `[[expect]]` from what the recording holds.

The recorded frames are handed, tick by tick at the times they were heard
(`TICK_S` grid), to the nodes that judge a run live: the scenario's operator
(its metrics; what it sends goes nowhere) and the observer (the verdicts). So
a run in one process or one process per node, in lockstep or in real time,
with any controller, is judged by the same code on the same frames, and a
lockstep recording gets the verdicts its run printed. A log without the rig's
truth channels (a real crane's: no rig bus) is judged on what it has: the
bounds (all on the true tool centre) and the checks that need the truth are
reported as not judged, never as passed. Any log python-can reads (BLF, ASC,
candump) is taken as the machine bus alone, its time from its first frame.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import can

from cranehil.dbc.codec import bus_codecs
from cranehil.rig.faults.observer import ObserverNode
from cranehil.rig.faults.verdicts import Verdict, bound_verdicts, judge
from cranehil.rig.operator.operator_node import OperatorNode
from cranehil.rig.recording.log_reader import FrameFilter, LogError, LogFrames
from cranehil.rig.scenario import Scenario
from cranehil.runtime.clock import TICK_S
from cranehil.runtime.frame import AnyFrame
from cranehil.runtime.node import Node


class DiscardingPort:
    """Where a replayed node's frames go: nowhere (a recording is read, never added to)."""

    def __init__(self, role: str):
        self.role = role

    def attach(self, hears: object = None) -> deque[AnyFrame]:
        return deque()

    def send(self, msg: AnyFrame, inbox: deque[AnyFrame]) -> bool:
        return True


@dataclass
class Judgement:
    """A run's metrics and verdicts, judged from what its log holds."""

    metrics: dict[str, float]
    bounds: dict[str, bool | None]   # None: not judged (no truth in the log)
    verdicts: list[Verdict]
    truth: bool
    ticks: int

    @property
    def failed(self) -> list[str]:
        """The judged checks that failed, by name."""
        return ([k for k, ok in self.bounds.items() if ok is False]
                + [f"expect[{v.index}] {v.check}" for v in self.verdicts if v.judged and not v.passed])

    @property
    def not_judged(self) -> list[str]:
        return ([k for k, ok in self.bounds.items() if ok is None]
                + [f"expect[{v.index}] {v.check}" for v in self.verdicts if not v.judged])

    def as_dict(self) -> dict:
        """As `run --json` has them, with the checks not judged listed apart (never in `passed`)."""
        passed = {**{k: ok for k, ok in self.bounds.items() if ok is not None},
                  **{f"expect[{v.index}] {v.check}": v.passed for v in self.verdicts if v.judged}}
        return {**self.metrics, "passed": passed, "not_judged": self.not_judged, "truth": self.truth,
                "ticks": self.ticks, "expectations": [v.as_dict() for v in self.verdicts]}


def recorded_frames(path: Path) -> tuple[Iterable[can.Message], bool]:
    """The log's frames with their channel as the bus (machine or rig) and the time they were heard on the run's
    clock (s; a log not of a rig run from its first frame, heard at the first tick), and whether the log has the
    plant's truth (the true tool centre, PlantTool)."""
    if path.suffix.lower() != ".mcap":
        return _python_can_log(path), False
    frames = LogFrames(path, heard=True)
    truth = "rig" in frames.topics.values() and _has_tool(path)
    return (frames if "run" in frames.metadata else _from_first_frame(frames)), truth


def _has_tool(path: Path) -> bool:
    return next(iter(LogFrames(path, FrameFilter({"rig"}, messages={"PlantTool"}))), None) is not None


def _python_can_log(path: Path) -> Iterator[can.Message]:
    """A log python-can reads, as the machine bus; a file it cannot read is named."""
    try:
        reader = can.LogReader(path)
        yield from _from_first_frame(reader, machine=True)
    except Exception as exc:   # python-can's readers raise their own kinds (BLFParseError, ValueError, ...)
        raise LogError(f"{path}: not a CAN log python-can reads ({type(exc).__name__}: {exc})") from None


def _from_first_frame(frames: Iterable[can.Message], machine: bool = False) -> Iterator[can.Message]:
    start = None
    for msg in frames:
        start = msg.timestamp if start is None else start
        msg.timestamp -= start - TICK_S   # heard at the first tick
        if machine:
            msg.channel = "machine"
        yield msg


def replay(nodes: list[Node], frames: Iterable[can.Message], period_s: float = TICK_S) -> int:
    """Hand the frames to the nodes at the ticks they were heard and tick the nodes as the run did: every tick
    but the one after the last (the frames of a run's last tick are heard after it). A frame stamped before the
    tick being handed over (a real-time log's two buses) comes with it. Returns the ticks run."""
    ports = {bus: DiscardingPort(bus) for bus in nodes[0].codecs}
    for node in nodes:
        node.attach(ports)
    ticked = -1   # the last tick run: the frames being handed over are heard at the next
    for msg in frames:
        heard = max(round(msg.timestamp / period_s), ticked + 1)
        for tick in range(ticked + 1, heard):
            _tick(nodes, tick * period_s)
        ticked = heard - 1
        for node in nodes:
            node.now = heard * period_s
            node.receive(msg.channel if msg.channel == "rig" else "machine", msg)
    return ticked + 1


def _tick(nodes: list[Node], now: float) -> None:
    for node in nodes:
        node.tick(now)


def judge_recording(path: Path, scenario: Scenario) -> Judgement:
    """Judge `scenario`'s bounds and expectations on the recording at `path`."""
    frames, truth = recorded_frames(path)
    codecs = bus_codecs()
    operator = OperatorNode(scenario, codecs)
    observer = ObserverNode(scenario.crane, codecs, truth=truth)
    ticks = replay([operator, observer], frames)
    metrics = operator.metrics() if truth else {}
    bounds = bound_verdicts(scenario.bounds, metrics) if truth else dict.fromkeys(scenario.bounds)
    verdicts = judge(scenario.expectations, scenario.faults, observer.seen, scenario.waypoints)
    return Judgement(metrics, bounds, verdicts, truth, ticks)


def describe(judgement: Judgement) -> list[str]:
    """The verdicts as lines of text: each bound and expectation with what was measured, pass, FAIL or not
    judged."""
    lines = [f"  {key:26s} {judgement.metrics.get(key, math.nan):.4g}  {verdict_word(ok)}"
             for key, ok in judgement.bounds.items()]
    lines += [f"  {v.expectation}: {v.measured:.4g} {v.unit}  {verdict_word(v.passed if v.judged else None)}"
              for v in judgement.verdicts]
    return lines


def verdict_word(passed: bool | None) -> str:
    """pass, FAIL, or not judged (None: the log has not the truth the check needs)."""
    return "not judged (no truth in the log)" if passed is None else "pass" if passed else "FAIL"
