"""Path-following metrics: distance to the path's polyline and to the reference trajectory at the same
instant (RMS and maximum), and each leg's direction at its start, heading under way and progress.

The reference trajectory is built here from the sources' rule (Bak & Hansen's ramp), not with the
controller's own set-point code: the judge must not share what it judges."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field


def distance_to_polyline(x: float, y: float, points: list[tuple[float, float]]) -> float:
    """Shortest distance (m) from (x, y) to the polyline through `points` (a single point: to it)."""
    if len(points) == 1:
        return math.hypot(x - points[0][0], y - points[0][1])
    best = math.inf
    for (ax, ay), (bx, by) in itertools.pairwise(points):
        dx, dy = bx - ax, by - ay
        seg2 = dx * dx + dy * dy
        t = 0.0 if seg2 == 0 else max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / seg2))
        best = min(best, math.hypot(x - ax - t * dx, y - ay - t * dy))
    return best


@dataclass
class ErrorStats:
    """RMS and maximum of a distance (m) sampled every tick."""

    samples: int = 0
    sum_sq: float = 0.0
    max_m: float = 0.0

    def add(self, error_m: float) -> None:
        self.samples += 1
        self.sum_sq += error_m * error_m
        self.max_m = max(self.max_m, error_m)

    @property
    def rms_m(self) -> float:
        return math.sqrt(self.sum_sq / self.samples) if self.samples else math.nan


@dataclass
class PathError(ErrorStats):
    """The distance to the polyline through `points`."""

    points: list[tuple[float, float]] = field(default_factory=list)

    def add_point(self, x: float, y: float) -> float:
        d = distance_to_polyline(x, y, self.points)
        self.add(d)
        return d


DIRECTION_SPAN_M = 0.03   # a leg's direction at its start is judged over its first 3 cm of motion ...
HEADING_SPAN = (0.2, 0.8)  # ... and its heading under way between 20 % and 80 % of its length
MIN_LEG_PROGRESS = 0.9    # a leg the crane covers less of than this has failed (a stall, or cut short)
# every metric a run reports, that a scenario's [bounds] may limit: (unit, what it measures, what inf means)
METRICS = {
    "path_error_rms_m": ("m", "RMS distance of the true tool centre from the planned path (the legs' polyline)", ""),
    "path_error_max_m": ("m", "largest distance of the true tool centre from the planned path", ""),
    "end_error_m": ("m", "distance of the tool centre from the path's end point when the run ends", ""),
    "tracking_error_rms_m": ("m", "RMS distance from where the commanded velocity, through the set-point ramp, "
                                  "puts the tool centre at each instant", ""),
    "tracking_error_max_m": ("m", "largest distance from that reference trajectory", ""),
    "direction_error_max_deg": ("deg", "worst angle between a leg and the tool centre's first 3 cm of motion on it",
                                "a leg on which the tool centre never moved 3 cm"),
    "heading_error_max_deg": ("deg", "worst angle between a leg and the tool centre's motion from 20 % to 80 % of "
                                     "it", "a leg the tool centre never got 80 % along"),
    "leg_shortfall_max": ("1", "the largest fraction of a leg not covered (below 0: overshot)", ""),
    "pump_energy_j": ("J", "what the task cost a load-sensing pump (Münzer §6.4.1)", ""),
    "residual_oscillation_max_m": ("m", "the largest ringing of the tool centre after a lever release", ""),
    "residual_oscillation_mean_m": ("m", "the mean ringing after the lever releases", ""),
}
METRIC_KEYS = tuple(METRICS)


class ReferenceTrajectory:
    """Where the tool centre should be at each instant: the operator's commanded velocity through the set-point
    ramp the sources prescribe (Bak & Hansen: each start and stop takes t_r ≥ 6/ω_n, here with ω_n from the
    nominal crane's §2.5 estimate at the pose where the motion starts; the velocity vector rate-limited as a
    whole), integrated from where the tool really started."""

    def __init__(self, x: float, y: float, max_accel_m_s2: float):
        self.x, self.y = x, y
        self.vx = self.vy = 0.0
        self.max_accel_m_s2 = max_accel_m_s2
        self.accel_m_s2 = max_accel_m_s2

    def start_motion(self, speed_m_s: float, natural_frequency_hz: float) -> None:
        """A move from rest at `speed_m_s` begins where the crane's lowest natural frequency is as given."""
        ramp_s = max(6.0 / (2.0 * math.pi * natural_frequency_hz), 0.1) if natural_frequency_hz > 0 else 0.1
        self.accel_m_s2 = min(self.max_accel_m_s2, speed_m_s / ramp_s)

    def advance(self, vx: float, vy: float, dt_s: float) -> tuple[float, float]:
        """One step towards the commanded velocity (m/s); the reference point (m) after it."""
        dvx, dvy = vx - self.vx, vy - self.vy
        dv, step = math.hypot(dvx, dvy), self.accel_m_s2 * dt_s
        if dv > step:
            dvx, dvy = dvx * step / dv, dvy * step / dv
        self.vx += dvx
        self.vy += dvy
        self.x += self.vx * dt_s
        self.y += self.vy * dt_s
        return self.x, self.y

    def move_to(self, x: float, y: float) -> None:
        """Re-anchor at rest (after manual lever work, where there is no tool-centre reference)."""
        self.x, self.y, self.vx, self.vy = x, y, 0.0, 0.0


@dataclass
class LegCheck:
    """One leg as the crane drove it: from where the tool was when the leg began, along the leg's direction."""

    start: tuple[float, float]
    direction: tuple[float, float]   # unit vector
    length_m: float
    direction_error_deg: float | None = None   # at the start (deg)
    heading_error_deg: float | None = None     # under way (deg)
    progress: float = 0.0   # fraction of the leg covered, along its direction
    _under_way: tuple[float, float] | None = None

    def add(self, x: float, y: float) -> None:
        dx, dy = x - self.start[0], y - self.start[1]
        self.progress = (dx * self.direction[0] + dy * self.direction[1]) / self.length_m
        if self.direction_error_deg is None and math.hypot(dx, dy) >= min(DIRECTION_SPAN_M, self.length_m / 2):
            self.direction_error_deg = self._angle_deg(dx, dy)
        if self._under_way is None and self.progress >= HEADING_SPAN[0]:
            self._under_way = (x, y)
        elif self.heading_error_deg is None and self.progress >= HEADING_SPAN[1] and self._under_way is not None:
            self.heading_error_deg = self._angle_deg(x - self._under_way[0], y - self._under_way[1])

    def _angle_deg(self, dx: float, dy: float) -> float:
        """The angle between a displacement and the leg's direction."""
        cos = (dx * self.direction[0] + dy * self.direction[1]) / math.hypot(dx, dy)
        return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def leg_metrics(legs: list[LegCheck]) -> dict[str, float]:
    """The legs' worst direction error at their start and heading error under way (deg; inf where a leg never
    got that far) and worst shortfall (fraction not covered)."""
    if not legs:
        return {}

    def worst(values: list[float | None]) -> float:
        return math.inf if None in values else max(values)

    return {"direction_error_max_deg": worst([leg.direction_error_deg for leg in legs]),
            "heading_error_max_deg": worst([leg.heading_error_deg for leg in legs]),
            "leg_shortfall_max": max(1.0 - leg.progress for leg in legs)}
