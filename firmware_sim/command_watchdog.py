"""Remote-command time-out: when valid commands stop, the valve goes to its fail-safe state.

A command is valid when it decoded with a good checksum and a rolling counter
that advanced. After `timeout_s` with no valid command the watchdog trips (the
valve raises DM1 with SPN_COMMAND_TIMEOUT). It releases only on a fresh valid
sequence: `recovery_frames` valid commands in a row, with nothing invalid
between them. Before the first valid sequence the valve is simply idle in its
fail-safe state, with no fault.
"""

from __future__ import annotations


class CommandWatchdog:
    def __init__(self, timeout_s: float, recovery_frames: int = 2):
        self.timeout_s = timeout_s
        self.recovery_frames = recovery_frames
        self.last_valid: float | None = None
        self.streak = 0
        self.active = False
        self.tripped = False
        self.trips = 0

    def valid(self, now: float) -> None:
        self.streak += 1
        self.last_valid = now
        if not self.active and self.streak >= self.recovery_frames:
            self.active = True
            self.tripped = False

    def invalid(self) -> None:
        self.streak = 0

    def update(self, now: float) -> bool:
        """True while commands may drive the valve; trips the time-out when they stopped."""
        if self.active and (self.last_valid is None or now - self.last_valid > self.timeout_s + 1e-9):
            self.active = False
            self.tripped = True
            self.trips += 1
            self.streak = 0
        return self.active
