"""The operator's script: a scenario's segments played in order, on the clock or by watching the tool.

`timed` (the thesis's tests): every segment lasts its scripted time, so a leg
is a velocity step of the leg's length over its speed. `seek`: a leg lasts
until the true tool centre has reached the leg's end, as a person watching the
tool drives it: the lever is let go when the remaining travel along the leg is
within `SEEK_TOLERANCE_M` plus what the tool covers at its present speed in
`STOP_LEAD_S` (a crane does not stop at once, and a person learns how far it
runs on), so a flow-limited crane still reaches its corners; a leg that takes
`SEEK_TIMEOUT` times its scripted time is given up (the crane has stalled).
Pauses, lever steps and rests last their time in both modes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cranehil.rig.scenario import SEEK_TIMEOUT, Scenario, Segment

SEEK_TOLERANCE_M = 0.005
STOP_LEAD_S = 0.3   # about half a ramp time and the valves' delay: how far ahead of the corner the lever goes back


@dataclass
class Running:
    """The segment being played, when it started (s) and, for a leg, where it ends (m, true coordinates)."""

    index: int
    segment: Segment
    start_s: float
    target: tuple[float, float] | None = None


class Script:
    def __init__(self, scenario: Scenario, origin: tuple[float, float]):
        """`origin`: the true tool centre at the start, where the scenario's waypoints are anchored."""
        self.segments = scenario.segments
        self.seek = scenario.operator == "seek"
        sx, sy = scenario.start_xy
        self.corners = [(x - sx + origin[0], y - sy + origin[1]) for x, y in scenario.waypoints]
        self.running: Running | None = None
        self._last: tuple[float, float, float] | None = None   # (time, x, y) of the previous update
        self.finished_s: float | None = None if self.segments else scenario.lead_in_s
        self._lead_in_s = scenario.lead_in_s

    def update(self, now: float, tool: tuple[float, float]) -> Running | None:
        """The segment to play at `now`, the tool centre being at `tool`; None before and after the script."""
        if self.finished_s is not None or now + 1e-9 < self._lead_in_s:
            return None
        if self.running is None:
            self.running = self._begin(0, self._lead_in_s)
        velocity = (0.0, 0.0)
        if self._last is not None and now > self._last[0]:
            dt = now - self._last[0]
            velocity = ((tool[0] - self._last[1]) / dt, (tool[1] - self._last[2]) / dt)
        self._last = (now, *tool)
        while self.running is not None and self._ended(self.running, now, tool, velocity):
            nxt = self.running.index + 1
            sought = self.seek and self.running.target is not None
            end_s = now if sought else self.running.start_s + self.running.segment.duration_s
            if nxt == len(self.segments):
                self.running, self.finished_s = None, end_s
            else:
                self.running = self._begin(nxt, end_s)
        return self.running

    def _begin(self, index: int, start_s: float) -> Running:
        seg = self.segments[index]
        target = self.corners[seg.leg + 1] if seg.leg is not None else None
        return Running(index, seg, start_s, target)

    def _ended(self, r: Running, now: float, tool: tuple[float, float], velocity: tuple[float, float]) -> bool:
        if not self.seek or r.target is None:
            return now + 1e-9 >= r.start_s + r.segment.duration_s
        if now + 1e-9 >= r.start_s + SEEK_TIMEOUT * r.segment.duration_s:
            return True
        ux, uy = r.segment.vx_m_s, r.segment.vy_m_s
        speed = math.hypot(ux, uy)
        ux, uy = ux / speed, uy / speed
        remaining = (r.target[0] - tool[0]) * ux + (r.target[1] - tool[1]) * uy
        running_on = max(velocity[0] * ux + velocity[1] * uy, 0.0) * STOP_LEAD_S
        return remaining <= SEEK_TOLERANCE_M + running_on
