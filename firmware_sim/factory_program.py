"""The factory-default CAN program: Auxiliary Valve Command → spool reference.

The commanded port flow (percent of the section's rated flow) and state
(extend / retract / block / float) become a signed flow demand; the inverse flow
characteristic turns it into a spool position with the dead-band compensated
(the spool jumps to the dead-band edge). A hysteresis filter decides when the
spool leaves the centre: it opens in a direction only above `on_fraction` of
rated flow and closes below half of it, so a demand that dithers around zero
does not make the spool chatter across the dead-band.
"""

from __future__ import annotations

from cranehil.model.flow_characteristic import FlowCharacteristic

STATE_BLOCKED, STATE_EXTEND, STATE_RETRACT, STATE_FLOATING = 0, 1, 2, 3


class FactoryProgram:
    def __init__(self, flow: FlowCharacteristic, rated_flow_m3s: float, on_fraction: float = 0.01):
        self.flow = flow
        self.rated_flow_m3s = rated_flow_m3s
        self.on_fraction = on_fraction
        self.direction = 0

    def demand_m3s(self, port_flow_pct: float, state: int) -> float:
        """Signed flow demand (m³/s, + extend) of one command."""
        q = min(max(port_flow_pct, 0.0), 100.0) / 100.0 * self.rated_flow_m3s
        if state == STATE_EXTEND:
            return q
        if state == STATE_RETRACT:
            return -q
        return 0.0

    def spool_reference(self, port_flow_pct: float, state: int) -> float:
        """Spool reference (fraction of stroke, + extend) for one command."""
        q = self.demand_m3s(port_flow_pct, state)
        fraction = q / self.rated_flow_m3s
        on, off = self.on_fraction, 0.5 * self.on_fraction
        if (self.direction > 0 and fraction <= off) or (self.direction < 0 and fraction >= -off):
            self.direction = 0
        if self.direction == 0:
            self.direction = 1 if fraction > on else -1 if fraction < -on else 0
        if self.direction == 0:
            return 0.0
        return self.flow.spool(q) if q * self.direction > 0 else 0.0

    def reset(self) -> None:
        self.direction = 0
