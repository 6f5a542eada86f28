"""The controller's supervisor: from what has arrived on the bus, which faults hold now (`Faults`), and their DTCs.

It owns the checks of everything the controller relies on (`supervision`):
the joint sensors fresh and plausible and agreeing with the valves' analog
inputs of the same joints, the strain gauge fresh while deflection
compensation is on, the cylinders' hoses whole, the valves heard from and not
reporting faults, the operator's input fresh while the crane moves, the
controller's own machine-bus interface not bus-off. During the first second,
sensors and valves never heard from, and valves that report faults (their
inputs not yet seen), are still starting up (`Faults.starting_up`: the valves
blocked, no fault). The node keeps the subscriptions, feeds the analog and
pressure frames in as they arrive, and asks `update(now, ...)` once a cycle.
"""

from __future__ import annotations

from dataclasses import dataclass

from cranehil.dbc import dm1
from cranehil.dbc.vocabulary import JOINT_PRESSURES, JOINT_SENSORS, Fmi
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.runtime.can_errors import BusError
from cranehil.runtime.node import Subscription

from .supervision import Agreement, SensorPlausibility, valve_faulted

STARTUP_GRACE_S = 1.0  # sensors and valves not yet heard from are not a fault during start-up
PLAUSIBLE_MARGIN = {"slew": 0.2, "shoulder": 0.15, "elbow": 0.15, "extension": 0.3}  # rad or m beyond the stops
PLAUSIBLE_RATE = {"slew": 1.0, "shoulder": 1.0, "elbow": 1.5, "extension": 1.5}     # rad/s or m/s
# A joint's CAN sensor against the valve's analog input of it, compared as each analog frame arrives (their
# samples at most about 30 ms apart: 1.5 mrad at 0.05 rad/s, 6 mm at 0.2 m/s; the analog input resolves 0.16 mrad
# and 0.3 mm): a disagreement of more than this (rad or m) for 0.3 s is a stuck, drifting or offset sensor.
AGREEMENT = {"slew": 0.005, "shoulder": 0.005, "elbow": 0.005, "extension": 0.015}
AGREEMENT_S = 0.3
# The pressure at a valve port and at its cylinder differ by the hose's loss (0.05 bar per L/min: a few bar);
# far more for longer than two pressure frames is a burst hose, the holding valve keeping the cylinder's side.
HOSE_LOSS_MAX_PA = 30e5
HOSE_CHECK_S = 0.15


@dataclass(frozen=True)
class Faults:
    """What holds at one cycle; `starting_up`: silent or faulted inputs that are not faults yet (start-up)."""

    stale: bool = False          # a sensor relied on has gone silent
    implausible: bool = False    # a sensor out of range, jumping, or disagreeing with its valve's analog input
    valve: bool = False          # a valve lost or reporting a fault
    operator: bool = False       # the operator's input lost while the crane moves
    hydraulic: bool = False      # a burst hose
    bus_off: bool = False        # the controller's own machine-bus interface is bus-off
    starting_up: bool = False

    @property
    def blocking(self) -> bool:
        """A fault that blocks every valve at once (losing the operator ramps to a stop instead)."""
        return self.stale or self.implausible or self.valve or self.hydraulic or self.bus_off

    def dtcs(self) -> list[dm1.Dtc]:
        """The DTCs these faults raise (the bus's own, foreign senders and bus state, come from the node)."""
        raised = ((self.stale, dm1.Dtc(dm1.SPN_SENSOR, Fmi.AbnormalUpdateRate)),
                  (self.implausible, dm1.Dtc(dm1.SPN_SENSOR, Fmi.Erratic)),
                  (self.hydraulic, dm1.Dtc(dm1.SPN_HYDRAULIC, Fmi.BelowNormal)),
                  (self.valve, dm1.Dtc(dm1.SPN_VALVE, Fmi.ConditionExists)),
                  (self.operator, dm1.Dtc(dm1.SPN_OPERATOR_INPUT, Fmi.AbnormalUpdateRate)))
        return [dtc for on, dtc in raised if on]


class Supervisor:
    def __init__(self, crane: CraneSpec, *, operator: Subscription, sensors: dict[str, Subscription],
                 strain: Subscription, valves: dict[str, Subscription]):
        """The node's subscriptions of what is supervised: the operator's command, each joint's sensor, the strain
        gauge and each joint's valve status."""
        self._operator = operator
        self._sensors = sensors
        self._strain = strain
        self._valves = valves
        self._plausible = {j: SensorPlausibility(crane.joint(j).minimum, crane.joint(j).maximum,
                                                 PLAUSIBLE_MARGIN[j], PLAUSIBLE_RATE[j]) for j in JOINTS}
        self._agreement = {j: Agreement(AGREEMENT[j], AGREEMENT_S) for j in JOINTS}
        self._hoses = {(j, side): Agreement(HOSE_LOSS_MAX_PA, HOSE_CHECK_S)
                       for j in JOINT_PRESSURES for side in ("Piston", "Rod")}

    def cross_check(self, joint: str, analog: dict[str, float], now: float) -> None:
        """A valve's analog reading of `joint` (its `ValveAnalogInputs`) against the joint's CAN sensor's latest."""
        sensor = self._sensors[joint]
        if sensor.values is not None and not sensor.is_stale(now):
            self._agreement[joint].check(sensor.values[JOINT_SENSORS[joint]], analog["Input1Converted"], now)

    def hose_check(self, joint: str, pressures: dict[str, float], now: float) -> None:
        """A joint's `CylinderPressures_*`: each side's cylinder pressure against its valve port's (Pa)."""
        for side in ("Piston", "Rod"):
            self._hoses[(joint, side)].check(pressures[f"{side}Pressure"], pressures[f"{side}PressureAtValve"], now)

    def operator_ok(self, now: float) -> bool:
        """The operator's command has arrived and is fresh."""
        return self._operator.values is not None and not self._operator.is_stale(now)

    def update(self, now: float, *, compensating: bool, calibrating: bool, moving: bool,
               bus_error: BusError | None) -> Faults:
        """The faults at `now`: `compensating` relies on the strain gauge, `calibrating` leaves the valves to the
        calibration tool (no valve fault), `moving` makes a lost operator a fault; `bus_error` is the machine
        bus's last error frame's reading."""
        relied_on = [*self._sensors.values(), *([self._strain] if compensating else [])]
        stale = [sub for sub in relied_on if sub.is_stale(now)]
        starting = now < STARTUP_GRACE_S and all(sub.rx_time is None for sub in stale)
        lost = [sub for sub in self._valves.values() if sub.is_stale(now)]
        reported = any(valve_faulted(sub.values) for sub in self._valves.values() if sub.values is not None)
        booting = now < STARTUP_GRACE_S and (reported or all(sub.rx_time is None for sub in lost))
        return Faults(
            stale=bool(stale) and not starting, implausible=self._implausible(), valve=not calibrating
            and not booting and (bool(lost) or reported), operator=not self.operator_ok(now) and moving,
            hydraulic=any(h.failed for h in self._hoses.values()),
            bus_off=bus_error is not None and bus_error.state == "bus-off",
            starting_up=(starting and bool(stale)) or (booting and (bool(lost) or reported)))

    def _implausible(self) -> bool:
        return any(not self._plausible[j].check(sub.values[JOINT_SENSORS[j]], sub.rx_time)
                   for j, sub in self._sensors.items() if sub.values is not None) or any(
            a.failed for a in self._agreement.values())

