"""The valves' dynamics from a crane file's `[valve_dynamics]` table, as the plant, the controller and the tools
read them: the electrical delay (ms in the file), the spool's 2nd-order natural frequency (rad/s) and damping
ratio, and the meter-out edge's drop at rated flow (bar in the file). SI in the dataclass."""

from __future__ import annotations

from dataclasses import dataclass

from cranehil.config import Config

from .units import BAR


@dataclass(frozen=True)
class ValveDynamics:
    delay_s: float
    natural_frequency_rad_s: float
    damping_ratio: float
    meter_out_dp_pa: float


def valve_dynamics_from(v: Config) -> ValveDynamics:
    """The dynamics from a crane file's `[valve_dynamics]` table."""
    return ValveDynamics(v.number("delay_ms", minimum=0.0) * 1e-3, v.number("natural_frequency_rad_s", minimum=1.0),
                         v.number("damping_ratio", minimum=0.05), v.number("meter_out_dp_bar", minimum=0.1) * BAR)
