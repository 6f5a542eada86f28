"""The joint velocity user program (Münzer §3.3.2): joint velocity reference → spool reference.

Open loop: the reference ω_ref goes through the geometry term K_g (cylinder
speed), the piston or rod area by direction (flow) and the inverse flow
characteristic with dead-band compensation (spool). Closed loop: the inverse
model sits after the summing point, and the integral action uses position
directly: the reference is integrated into a position reference that is
compared with the measured joint position, a P position loop with velocity
feed-forward, plus a small integral on the position error. `hold` keeps the
present position reference.
"""

from __future__ import annotations

from cranehil.model.crane import JointSpec

from .deadband import DeadbandCompensator


class JointVelocityProgram:
    def __init__(self, joint: JointSpec, compensator: DeadbandCompensator, kp_per_s: float, ki_per_s2: float):
        self.joint = joint
        self.compensator = compensator
        self.kp_per_s = kp_per_s
        self.ki_per_s2 = ki_per_s2
        self.position_ref: float | None = None
        self.integral = 0.0

    def reset(self) -> None:
        self.position_ref = None
        self.integral = 0.0
        self.compensator.reset()

    def spool_reference(self, rate_ref: float, measured: float, dt_s: float, hold: bool = False) -> float:
        """Spool reference for a joint rate reference (rad/s, m/s for the extension) at position `measured`."""
        if self.position_ref is None:
            self.position_ref = measured
        if hold:
            rate_ref = 0.0
        lo, hi = self.joint.minimum, self.joint.maximum
        self.position_ref = min(max(self.position_ref + rate_ref * dt_s, lo), hi)
        error = self.position_ref - measured
        self.integral = min(max(self.integral + error * dt_s, -0.05), 0.05)
        rate = rate_ref + self.kp_per_s * error + self.ki_per_s2 * self.integral
        speed = self.joint.geometry.gain(measured) * rate
        return self.compensator.spool(speed * self.joint.areas.area(speed))
