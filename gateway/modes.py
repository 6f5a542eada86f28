"""The controller's mode machine: off, manual per-joint, coordinated, calibration, stopping, fault.

Transitions, evaluated once per cycle from the operator's request, the
dead-man, whether operator input is fresh, the supervision's fault verdict and
whether the set-points have ramped to rest:

- any fault → FAULT at once (the valves are blocked); FAULT latches until the
  fault has cleared and the operator selects Off, and only then goes to OFF;
- OFF → MANUAL or COORDINATED when requested with the dead-man pressed;
  OFF → CALIBRATION when requested (the controller then leaves the valves to
  the calibration tool and sends them nothing);
- MANUAL or COORDINATED → STOPPING when the dead-man is released, operator
  input is lost, or another mode is requested; STOPPING ramps the running
  motion to rest and then goes to OFF (a new mode starts from there, so
  switching between manual and coordinated always passes through a stop);
- CALIBRATION → OFF when anything else is requested or the operator is lost.
"""

from __future__ import annotations

from dataclasses import dataclass

OFF, MANUAL, COORDINATED, CALIBRATION, STOPPING, FAULT = range(6)
NAMES = ("Off", "Manual", "Coordinated", "Calibration", "Stopping", "Fault")


@dataclass(frozen=True)
class ModeInputs:
    requested: int | None   # the operator's Mode signal; None when operator input is lost or invalid
    deadman: bool
    fault: bool
    at_rest: bool           # the running motion's set-points have ramped to zero


class ModeMachine:
    def __init__(self) -> None:
        self.mode = OFF
        self.motion = OFF   # MANUAL or COORDINATED while that motion runs or is stopping

    def update(self, i: ModeInputs) -> int:
        if i.fault:
            self.mode, self.motion = FAULT, OFF
        elif self.mode == FAULT:
            if i.requested == OFF:
                self.mode = OFF
        elif self.mode == OFF:
            if i.requested in (MANUAL, COORDINATED) and i.deadman:
                self.mode = self.motion = i.requested
            elif i.requested == CALIBRATION:
                self.mode = CALIBRATION
        elif self.mode in (MANUAL, COORDINATED):
            if i.requested != self.mode or not i.deadman:
                self.mode = STOPPING
        elif self.mode == STOPPING:
            if i.at_rest:
                self.mode, self.motion = OFF, OFF
        elif self.mode == CALIBRATION and i.requested != CALIBRATION:
            self.mode = OFF
        return self.mode

    @property
    def moving(self) -> bool:
        """True while a motion law runs (its own mode, or ramping it down)."""
        return self.mode in (MANUAL, COORDINATED, STOPPING)
