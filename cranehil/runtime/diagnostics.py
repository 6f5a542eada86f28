"""DM1 reporting for any node: once a second, and at once when the set of active DTCs changes (J1939-73)."""

from __future__ import annotations

from collections.abc import Callable

from cranehil.dbc import dm1

from .node import Node


class Dm1Reporter:
    def __init__(self, node: Node, active: Callable[[], list[dm1.Dtc]]):
        self.node = node
        self.active = active
        self._last: tuple[tuple[int, int], ...] = ()
        node.every("machine", "DM1", self._values)

    def _values(self, now: float) -> dict[str, int]:
        dtcs = self.active()
        self._last = tuple((d.spn, d.fmi) for d in dtcs)
        return dm1.dm1_values(dtcs, amber=bool(dtcs))

    def update(self) -> None:
        """Call after each step: sends DM1 now if a fault appeared or cleared."""
        dtcs = self.active()
        if tuple((d.spn, d.fmi) for d in dtcs) != self._last:
            self.node.send("machine", "DM1", self._values(self.node.now))
