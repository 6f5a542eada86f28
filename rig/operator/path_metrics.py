"""Path-following metrics: distance from the tool centre to the reference polyline, RMS and maximum."""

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
class PathError:
    points: list[tuple[float, float]]
    samples: int = 0
    sum_sq: float = 0.0
    max_m: float = 0.0
    trace: list[float] = field(default_factory=list)

    def add(self, x: float, y: float) -> float:
        d = distance_to_polyline(x, y, self.points)
        self.samples += 1
        self.sum_sq += d * d
        self.max_m = max(self.max_m, d)
        return d

    @property
    def rms_m(self) -> float:
        return math.sqrt(self.sum_sq / self.samples) if self.samples else math.nan
