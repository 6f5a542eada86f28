"""Service access by seed and key: parameter writes are refused until it is granted.

A seed request returns a fresh non-zero 32-bit seed; the right key (see
`cranehil.dbc.security`) grants access, a wrong one costs an attempt, and
after `max_attempts` wrong keys the valve refuses for `lockout_s`. Access ends
with a lock request or a restart. Seeds come from the valve's own seeded
generator, so lockstep runs stay reproducible.
"""

from __future__ import annotations

import numpy as np

from cranehil.dbc.security import service_key
from cranehil.dbc.vocabulary import UnlockResult


class ServiceAccess:
    def __init__(self, rng: np.random.Generator, max_attempts: int = 3, lockout_s: float = 10.0):
        self.rng = rng
        self.max_attempts = max_attempts
        self.lockout_s = lockout_s
        self.unlocked = False
        self.attempts_left = max_attempts
        self._seed: int | None = None
        self._locked_out_until = -1.0

    def request_seed(self, now: float) -> tuple[int, int]:
        """(`UnlockResult`, seed)."""
        if now < self._locked_out_until:
            return UnlockResult.LockedOut, 0
        self._seed = int(self.rng.integers(1, 2**32))
        return UnlockResult.Seed, self._seed

    def send_key(self, key: int, now: float) -> int:
        if now < self._locked_out_until:
            return UnlockResult.LockedOut
        if self._seed is not None and key == service_key(self._seed):
            self.unlocked = True
            self.attempts_left = self.max_attempts
            self._seed = None
            return UnlockResult.Granted
        self._seed = None  # a seed is good for one key only
        self.attempts_left -= 1
        if self.attempts_left <= 0:
            self._locked_out_until = now + self.lockout_s
            self.attempts_left = self.max_attempts
            return UnlockResult.LockedOut
        return UnlockResult.Denied

    def lock(self) -> int:
        self.unlocked = False
        self._seed = None
        return UnlockResult.Locked
