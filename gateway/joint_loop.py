"""Joint loop closed in the controller for valves running the factory program (Münzer §3.3, Bak & Hansen).

The joint reference is the integral of the joint velocity reference. The joint
rate command is feed-forward plus PI on the position error; the geometry term
K_g turns it into a cylinder speed, the piston or rod area (by direction) into
a flow, and the section's rated flow into the Auxiliary Valve Command's port
flow percentage and state. The valve compensates its own dead-band.
"""

from __future__ import annotations

from dataclasses import dataclass

from cranehil.dbc.vocabulary import ValveState
from cranehil.model.crane import JointSpec

KP_PER_S, KI_PER_S2 = 1.5, 0.3  # the controller's default position-loop gains, where the crane is stiff ...
KP_PER_S_PER_HZ = 0.3           # ... and kp at most this times the lowest natural frequency (`cranehil stability`)


def position_gains(natural_frequency_hz: float, kp_max: float = KP_PER_S, ki_max: float = KI_PER_S2,
                   kp_per_hz: float = KP_PER_S_PER_HZ) -> tuple[float, float]:
    """(kp 1/s, ki 1/s²) at the estimated lowest natural frequency (Hz).

    The position loop on the cylinder-side angle of a bending beam takes
    damping out of the lowest mode in proportion to kp (Münzer ch. 4's coupled
    model, `tools/coupled_model.py`), so where the crane is soft (long, high,
    loaded) both gains scale down with the frequency; `math.inf` keeps them fixed.
    """
    if natural_frequency_hz <= 0.0 or kp_max <= 0.0:
        return kp_max, ki_max
    scale = min(1.0, kp_per_hz * natural_frequency_hz / kp_max)
    return kp_max * scale, ki_max * scale


@dataclass
class JointLoop:
    joint: JointSpec
    kp_per_s: float
    ki_per_s2: float
    min_flow_pct: float = 0.5
    reference: float | None = None
    integral: float = 0.0

    def reset(self, measured: float) -> None:
        self.reference = measured
        self.integral = 0.0

    def flow_demand(self, rate: float, measured: float) -> float:
        """Signed flow (m³/s) that moves the joint at `rate` from position `measured`."""
        speed = self.joint.geometry.gain(measured) * rate
        return speed * self.joint.areas.area(speed)

    def feedback_flow(self, measured: float, dt_s: float) -> float:
        """Signed flow (m³/s) the PI asks for on top of the feed-forward at the present error."""
        if self.reference is None:
            return 0.0
        error = self.reference - measured
        return self.flow_demand(self.kp_per_s * error + self.ki_per_s2 * (self.integral + error * dt_s), measured)

    def update(self, rate_ref: float, measured: float, dt_s: float) -> tuple[float, int]:
        """Port flow (%) and `ValveState` for this cycle."""
        if self.reference is None:
            self.reset(measured)
        self.reference = min(max(self.reference + rate_ref * dt_s, self.joint.minimum), self.joint.maximum)
        error = self.reference - measured
        rate = rate_ref + self.kp_per_s * error + self.ki_per_s2 * (self.integral + error * dt_s)
        flow = self.flow_demand(rate, measured)
        pct = abs(flow) / self.joint.rated_flow_m3s * 100.0
        if pct < 100.0:
            self.integral += error * dt_s  # conditional integration: no wind-up while saturated
        pct = min(pct, 100.0)
        if pct < self.min_flow_pct:
            return 0.0, ValveState.Blocked
        return pct, ValveState.Extend if flow > 0 else ValveState.Retract
