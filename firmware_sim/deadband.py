"""Dead-band compensation behind a hysteresis filter: a signed flow demand → a spool position.

The inverse flow characteristic puts the spool at the dead-band edge plus the
travel for the demanded flow. The spool leaves the centre only when the demand
exceeds `on_fraction` of rated flow and returns when it falls to half of that,
so a demand that dithers around zero does not make the spool chatter across
the dead-band (Münzer §3.3.1).
"""

from __future__ import annotations

from cranehil.model.flow_characteristic import FlowCharacteristic


class DeadbandCompensator:
    def __init__(self, flow: FlowCharacteristic, rated_flow_m3s: float, on_fraction: float = 0.01):
        self.flow = flow
        self.rated_flow_m3s = rated_flow_m3s
        self.on_fraction = on_fraction
        self.direction = 0

    def spool(self, demand_m3s: float) -> float:
        """Spool reference (fraction of stroke, + extend) for a signed flow demand."""
        fraction = demand_m3s / self.rated_flow_m3s
        on, off = self.on_fraction, 0.5 * self.on_fraction
        if (self.direction > 0 and fraction <= off) or (self.direction < 0 and fraction >= -off):
            self.direction = 0
        if self.direction == 0:
            self.direction = 1 if fraction > on else -1 if fraction < -on else 0
        if self.direction == 0 or demand_m3s * self.direction <= 0:
            return 0.0
        return self.flow.spool(demand_m3s)

    def reset(self) -> None:
        self.direction = 0
