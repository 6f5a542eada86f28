"""Robust stability of the coupled joint loops over the envelope (Münzer ch. 4, §4.3.2).

At each configuration and load of a grid over the envelope, in each direction
of motion, the closed loop of `coupled_model` is built over a 3-level grid of
the estimation errors (flow gain and geometry term per joint, and the
natural-frequency estimate that schedules the damping and the position
loop's gains), each within
[1/(1+e), 1/(1−e)] for an estimation error e (20 %: 0.83-1.25, as in the
thesis). Its characteristic polynomial's coefficients (monic) give an
interval polynomial whose four Kharitonov polynomials are checked: their
stability degree (largest real part of a root, 1/s) is the configuration's
robust margin. Kharitonov treats the coefficients as independent, which they
are not, so it is conservative; the error box's corners are also checked one
by one, and a corner with a root in the right half-plane is a real instability,
not a conservative one.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from cranehil.model.crane import CraneSpec
from cranehil.model.structure import StructureSpec
from cranehil.model.valve_dynamics import ValveDynamics

from .coupled_model import Gains, operating_point, system_matrix
from .envelope import ENVELOPE
from .kharitonov import coefficients_from_roots, kharitonov_polynomials, roots_of

N_ERRORS = 5   # flow gain ×2, geometry term ×2, natural-frequency estimate


@dataclass(frozen=True)
class Checked:
    shoulder_deg: float
    elbow_deg: float
    extension_m: float
    load_kg: float
    raising: bool
    nominal_degree: float       # largest real part of the roots with exact estimates (1/s)
    corner_degree: float        # the worst corner of the error box
    worst_corner: tuple[float, ...]  # its (K_f/K̂_f shoulder, elbow, K_g/K̂_g shoulder, elbow, f̂/f)
    kharitonov_degree: float    # the worst of the four Kharitonov polynomials
    kharitonov_roots: np.ndarray  # all four polynomials' roots (1/s), for the root plot (Münzer fig. 4.7-4.9)

    @property
    def robust(self) -> bool:
        return self.kharitonov_degree < 0.0

    @property
    def corner_unstable(self) -> bool:
        return self.corner_degree >= 0.0


def error_levels(estimation_error: float) -> tuple[float, float, float]:
    """True/estimated ratios for an estimate off by ±`estimation_error` (0.2 → 0.833, 1, 1.25)."""
    if not 0.0 <= estimation_error < 1.0:
        raise ValueError(f"estimation error must be in [0, 1), not {estimation_error}")
    return 1.0 / (1.0 + estimation_error), 1.0, 1.0 / (1.0 - estimation_error)


def check_point(crane: CraneSpec, gains: Gains, valve: ValveDynamics, point: dict[str, float], raising: bool,
                estimation_error: float, structure: StructureSpec | None = None) -> Checked:
    """Nominal, corner and Kharitonov stability degrees at one configuration and direction."""
    structure = structure or crane.structure
    op = operating_point(crane, structure, math.radians(point["shoulder_deg"]), math.radians(point["elbow_deg"]),
                         point["extension_m"], point["load_kg"], raising)
    levels = error_levels(estimation_error)
    samples = list(itertools.product(levels, repeat=N_ERRORS))
    mats = np.array([system_matrix(op, valve, gains, np.array(e[0:2]), np.array(e[2:4]), e[4])
                     for e in samples])
    roots = np.linalg.eigvals(mats)
    degrees = roots.real.max(axis=1)
    coeffs = coefficients_from_roots(roots)
    k_roots = np.concatenate([roots_of(p) for p in kharitonov_polynomials(coeffs.min(axis=0),
                                                                          coeffs.max(axis=0)).values()])
    corners = [k for k, e in enumerate(samples) if all(v != 1.0 for v in e)] or [0]
    worst = max(corners, key=lambda k: degrees[k])
    return Checked(point["shoulder_deg"], point["elbow_deg"], point["extension_m"], point["load_kg"], raising,
                   nominal_degree=float(degrees[samples.index((1.0,) * N_ERRORS)]),
                   corner_degree=float(degrees[worst]), worst_corner=tuple(samples[worst]),
                   kharitonov_degree=float(k_roots.real.max()), kharitonov_roots=k_roots)


def check_envelope(crane: CraneSpec, gains: Gains, envelope: dict[str, Iterable[float]] | None = None,
                   estimation_error: float = 0.2,
                   progress: Callable[[int], object] | None = None) -> list[Checked]:
    """Every grid point of the envelope, raising and lowering."""
    envelope = envelope or ENVELOPE
    structure, valve = crane.structure, crane.valve_dynamics
    keys = list(ENVELOPE)
    rows = []
    for values in itertools.product(*(envelope[k] for k in keys)):
        point = dict(zip(keys, (float(v) for v in values), strict=True))
        for raising in (True, False):
            rows.append(check_point(crane, gains, valve, point, raising, estimation_error, structure))
            if progress:
                progress(1)
    return rows
