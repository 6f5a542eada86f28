"""The first plant: rigid links and ideal, pressure-compensated flow.

State is the joint coordinates (slew, α, β in rad; L2 in m) and the physical
spool positions (fraction of stroke). Each spool follows its reference as a
first-order lag; flow follows the valve's flow characteristic regardless of
load (the pump never runs out here); cylinder speed is flow over the piston or
rod area by direction, and the joint rate is cylinder speed over the geometry
term K_g. Joints stop hard at their end stops. Integrated with fixed explicit
steps of `dt_s`: with no pressure states there is nothing stiff, and the spool
lag is resolved exactly by its exponential.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.model.kinematics import forward


@dataclass
class PlantState:
    q: dict[str, float]
    spool: dict[str, float] = field(default_factory=lambda: dict.fromkeys(JOINTS, 0.0))


class RigidCrane:
    def __init__(self, crane: CraneSpec, spool_tau_s: float = 0.03, dt_s: float = 0.002):
        self.crane = crane
        self.spool_tau_s = spool_tau_s
        self.dt_s = dt_s
        self._decay = math.exp(-dt_s / spool_tau_s)

    def joint_rate(self, joint: str, q: float, spool: float) -> float:
        spec = self.crane.joint(joint)
        flow = spec.flow.flow(spool)
        speed = flow / spec.areas.area(flow)
        return speed / spec.geometry.gain(q)

    def advance(self, state: PlantState, spool_refs: dict[str, float], duration_s: float) -> PlantState:
        steps = max(1, round(duration_s / self.dt_s))
        q, spool = dict(state.q), dict(state.spool)
        for _ in range(steps):
            for j in JOINTS:
                ref = spool_refs.get(j, 0.0)
                spool[j] = ref + (spool[j] - ref) * self._decay
                spec = self.crane.joint(j)
                value = q[j] + self.joint_rate(j, q[j], spool[j]) * self.dt_s
                q[j] = min(max(value, spec.minimum), spec.maximum)
        return PlantState(q, spool)

    def tool_centre(self, state: PlantState) -> tuple[float, float]:
        q = state.q
        return forward(self.crane.l1_m, q["shoulder"], q["elbow"], q["extension"])
