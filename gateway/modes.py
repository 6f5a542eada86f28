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

from cranehil.dbc.vocabulary import ControllerMode, OperatorMode

MOTIONS = {OperatorMode.Manual: ControllerMode.Manual,   # the motions the operator can request → their modes
           OperatorMode.Coordinated: ControllerMode.Coordinated}


@dataclass(frozen=True)
class ModeInputs:
    requested: int | None   # the operator's `OperatorMode`; None when operator input is lost or invalid
    deadman: bool
    fault: bool
    at_rest: bool           # the running motion's set-points have ramped to zero


class ModeMachine:
    def __init__(self) -> None:
        self.mode = ControllerMode.Off
        self.motion = ControllerMode.Off   # Manual or Coordinated while that motion runs or is stopping

    def update(self, i: ModeInputs) -> int:
        """The `ControllerMode` for this cycle."""
        if i.fault:
            self.mode, self.motion = ControllerMode.Fault, ControllerMode.Off
        elif self.mode == ControllerMode.Fault:
            if i.requested == OperatorMode.Off:
                self.mode = ControllerMode.Off
        elif self.mode == ControllerMode.Off:
            if i.requested in MOTIONS and i.deadman:
                self.mode = self.motion = MOTIONS[i.requested]
            elif i.requested == OperatorMode.Calibration:
                self.mode = ControllerMode.Calibration
        elif self.mode in (ControllerMode.Manual, ControllerMode.Coordinated):
            if MOTIONS.get(i.requested) != self.mode or not i.deadman:
                self.mode = ControllerMode.Stopping
        elif self.mode == ControllerMode.Stopping:
            if i.at_rest:
                self.mode, self.motion = ControllerMode.Off, ControllerMode.Off
        elif self.mode == ControllerMode.Calibration and i.requested != OperatorMode.Calibration:
            self.mode = ControllerMode.Off
        return self.mode

    @property
    def moving(self) -> bool:
        """True while a motion law runs (its own mode, or ramping it down)."""
        return self.mode in (ControllerMode.Manual, ControllerMode.Coordinated, ControllerMode.Stopping)
