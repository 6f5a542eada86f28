"""Manual per-joint mode: the operator's levers drive the valves one by one, as on a conventional crane.

Each lever (−100..100 %) is a fraction of the section's rated flow. The lever
values are rate-limited so that a full stroke takes the ramp time (the same
t_r ≥ 6/ω_n rule as the coordinated set-points), and releasing a lever ramps
its joint to rest. With valves in the factory program the fraction is the
Auxiliary Valve Command's flow; with valves in the joint velocity program it
becomes a joint rate through the cylinder area and the geometry term.
"""

from __future__ import annotations

from cranehil.model.crane import JointSpec


class LeverRamp:
    def __init__(self, joints: tuple[str, ...]):
        self.values = dict.fromkeys(joints, 0.0)

    def update(self, targets: dict[str, float], dt_s: float, ramp_time_s: float) -> dict[str, float]:
        """Move each lever fraction towards its target by at most dt/ramp_time (a full stroke per ramp time)."""
        step = dt_s / max(ramp_time_s, dt_s)
        for joint, value in self.values.items():
            target = min(max(targets.get(joint, 0.0), -1.0), 1.0)
            self.values[joint] = value + min(max(target - value, -step), step)
        return dict(self.values)

    def reset(self) -> None:
        self.values = dict.fromkeys(self.values, 0.0)

    @property
    def at_rest(self) -> bool:
        return all(v == 0.0 for v in self.values.values())


def lever_rate(joint: JointSpec, fraction: float, position: float) -> float:
    """Joint rate (rad/s or m/s) for a lever `fraction` of the rated flow at joint `position`."""
    flow = fraction * joint.rated_flow_m3s
    speed = flow / joint.areas.area(flow)
    return speed / joint.geometry.gain(position)
