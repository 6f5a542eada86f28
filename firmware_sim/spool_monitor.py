"""Spool monitoring: the actual spool position away from its reference for too long is a fault.

A PVG spool that sticks or a broken position feedback must not go unnoticed:
when |reference − actual| stays above `tolerance` (fraction of stroke) for
longer than `time_s`, the monitor latches a fault; the valve goes to its
fail-safe state. The latch clears only when the spool is back at neutral and
a fresh valid command sequence arrives (`clear`).
"""

from __future__ import annotations


class SpoolMonitor:
    def __init__(self, tolerance: float = 0.15, time_s: float = 0.5):
        self.tolerance = tolerance
        self.time_s = time_s
        self._since: float | None = None
        self.faulted = False
        self.occurrences = 0

    def update(self, now: float, reference: float, actual: float) -> bool:
        """True while the spool is healthy."""
        if abs(reference - actual) > self.tolerance:
            if self._since is None:
                self._since = now
            elif now - self._since > self.time_s + 1e-9 and not self.faulted:
                self.faulted = True
                self.occurrences += 1
        else:
            self._since = None
        return not self.faulted

    def clear(self, actual: float) -> None:
        if self.faulted and abs(actual) <= self.tolerance:
            self.faulted = False
            self._since = None
