"""The cylinders' friction against the data sheet's, from the extension's steady holds.

Moving steadily, the extension cylinder's force (pressures at the cylinder) carries the moving sections, the
tool and the payload along the beam and the seals' friction: F − m₃·g·sin(α + β) = f·(c_v·v + F_c·sign v),
with c_v and F_c the data sheet's viscous and Coulomb friction and f their common scale, fitted by least
squares. The boom joints' gravity torques are tens of times their friction, so they do not show it.
"""

from __future__ import annotations

import math

import numpy as np

from cranehil.dbc.vocabulary import JOINT_PRESSURES, JOINT_SENSORS
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.model.units import G
from cranehil.rig.plant.dynamics.cylinders import COULOMB_SPEED_M_S

from .bus_log import BusLog
from .estimate import Estimate
from .holds import Span, window_mean, window_slope

MIN_SPEED_M_S = 0.01
MIN_HOLDS = 4


def fit_friction(log: BusLog, crane: CraneSpec, spans: list[Span], moving_mass_kg: float) -> Estimate:
    """The friction scale from the extension's holds `spans` (the valve alone); `moving_mass_kg`: the sections,
    tool and payload the cylinder carries."""
    spec = crane.joint("extension")
    coulomb = float(crane.tables.section("hydraulics").get("coulomb_n", list)[JOINTS.index("extension")])
    viscous = crane.structure.viscous_n_per_m_s
    x, y = [], []
    for span in spans:
        speed, _ = window_slope(*log.signal("ExtensionLength", "ExtensionLength"), span)
        angles = [window_mean(*log.signal(JOINT_SENSORS[j], JOINT_SENSORS[j]), span) for j in ("shoulder", "elbow")]
        message = JOINT_PRESSURES["extension"]
        force = (window_mean(*log.signal(message, "PistonPressure"), span) * spec.areas.piston_m2
                 - window_mean(*log.signal(message, "RodPressure"), span) * spec.areas.annulus_m2)
        if not np.isfinite([speed, force, *angles]).all() or abs(speed) < MIN_SPEED_M_S:
            continue
        x.append(viscous * speed + coulomb * math.tanh(speed / COULOMB_SPEED_M_S))
        y.append(force - moving_mass_kg * G * math.sin(sum(angles)))
    if len(x) < MIN_HOLDS:
        return Estimate.not_identified(1.0, "1", f"{len(x)} steady extension hold(s), {MIN_HOLDS} needed")
    xa, ya = np.array(x), np.array(y)
    scale = float(np.dot(xa, ya) / np.dot(xa, xa))
    if not scale > 0:
        return Estimate.not_identified(1.0, "1", f"the holds give a friction scale of {scale:.3g}: not physical")
    residual = np.sum((ya - scale * xa) ** 2) / max(len(xa) - 1, 1)
    return Estimate(scale, float(math.sqrt(residual / np.dot(xa, xa))), True, "1", f"{len(x)} extension holds")
