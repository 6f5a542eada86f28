"""The factory-default CAN program: Auxiliary Valve Command → spool reference.

The commanded port flow (percent of the section's rated flow) and state
(extend / retract / block / float) become a signed flow demand, and the
dead-band compensator turns it into a spool position.
"""

from __future__ import annotations

from cranehil.dbc.vocabulary import ValveState

from .deadband import DeadbandCompensator


class FactoryProgram:
    def __init__(self, compensator: DeadbandCompensator):
        self.compensator = compensator

    def demand_m3s(self, port_flow_pct: float, state: int) -> float:
        """Signed flow demand (m³/s, + extend) of one command (`state` a `ValveState`)."""
        q = min(max(port_flow_pct, 0.0), 100.0) / 100.0 * self.compensator.rated_flow_m3s
        if state == ValveState.Extend:
            return q
        if state == ValveState.Retract:
            return -q
        return 0.0

    def spool_reference(self, port_flow_pct: float, state: int) -> float:
        """Spool reference (fraction of stroke, + extend) for one command."""
        return self.compensator.spool(self.demand_m3s(port_flow_pct, state))

    def reset(self) -> None:
        self.compensator.reset()
