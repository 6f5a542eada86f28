"""Faults in the crane itself: a stuck or slow spool, a pump that loses flow, a burst hose, a load that falls off.

The plant node asks for the spool references the physical spools follow
(`spool_stuck`: the spool stays where it was at the fault's start, whatever
the valve asks; `spool_slow`: it follows through a first-order lag of
`tau_s`), and once a tick lets the faults start and end on the plant's
parameters: `pump_loss` scales the pump's flow by `flow_scale`, `hose_burst`
opens an orifice the size of the hose's bore (`bore_mm`) from a chamber's
port to tank (`rig/plant/dynamics/cylinders.py`: through the port's holding valve
where it has one), `load_drop` takes the payload off for good.
"""

from __future__ import annotations

import math

from cranehil.model.crane import JOINTS
from cranehil.rig.plant import dynamics
from cranehil.rig.plant.crane_plant import CranePlant
from cranehil.rig.plant.physics import set_payload

from .spec import Fault

PLANT_KINDS = ("spool_stuck", "spool_slow", "pump_loss", "hose_burst", "load_drop")
DISCHARGE_COEFFICIENT = 0.7   # a sharp-edged burst
OIL_DENSITY_KG_M3 = 870.0


def hose_orifice_gain(bore_mm: float) -> float:
    """Orifice gain (m³/s/√Pa) of a hose burst open over its bore: Cd·A·√(2/ρ)."""
    area = math.pi * (bore_mm / 1000.0) ** 2 / 4.0
    return DISCHARGE_COEFFICIENT * area * math.sqrt(2.0 / OIL_DENSITY_KG_M3)


class PlantFaults:
    def __init__(self, faults: list[Fault]):
        self.faults = [f for f in faults if f.kind in PLANT_KINDS]
        self._state: dict[int, float] = {}   # per started fault: the held or filtered spool, or the nominal flow
        self._ended: set[int] = set()

    def __bool__(self) -> bool:
        return bool(self.faults)

    def update(self, plant: CranePlant, now: float) -> None:
        """Start and end the faults whose time has come."""
        for f in self.faults:
            if f.index not in self._state and f.active(now):
                self._state[f.index] = self._start(f, plant)
            elif f.index in self._state and f.index not in self._ended and now >= f.end_s - 1e-9:
                self._ended.add(f.index)
                self._end(f, plant)

    def spool_references(self, refs: dict[str, float], now: float, dt_s: float) -> dict[str, float]:
        """What the physical spools follow when a valve asks for `refs`."""
        for f in self.faults:
            if f.kind not in ("spool_stuck", "spool_slow") or f.index not in self._state or not f.active(now):
                continue
            if f.kind == "spool_slow":
                held = self._state[f.index]
                self._state[f.index] = held + (1.0 - math.exp(-dt_s / f.params["tau_s"])) * (refs[f.target] - held)
            refs = {**refs, f.target: self._state[f.index]}
        return refs

    @staticmethod
    def _start(f: Fault, plant: CranePlant) -> float:
        p, sc = plant.physics, plant.physics.scalars
        if f.kind in ("spool_stuck", "spool_slow"):
            return plant.spool(f.target)
        if f.kind == "pump_loss":
            nominal = float(sc[dynamics.Q_PUMP])
            sc[dynamics.Q_PUMP] = nominal * f.params["flow_scale"]
            return nominal
        if f.kind == "hose_burst":
            _burst_hose(plant, f)[...] = hose_orifice_gain(f.params["bore_mm"])
        elif f.kind == "load_drop":
            set_payload(sc, p.structure.tool_mass_kg, 0.0, 0.0, p.rope_ea_n)
        else:
            raise ValueError(f"{f.kind} is no plant fault")
        return 0.0

    def _end(self, f: Fault, plant: CranePlant) -> None:
        if f.kind == "pump_loss":
            plant.physics.scalars[dynamics.Q_PUMP] = self._state[f.index]
        elif f.kind == "hose_burst":
            _burst_hose(plant, f)[...] = 0.0


def _burst_hose(plant: CranePlant, f: Fault):
    """The plant's burst-orifice cell (a 0-d view) of the hose `f` names."""
    column = dynamics.HYD_BURST_A if f.params["chamber"] == "A" else dynamics.HYD_BURST_B
    return plant.physics.hyd[JOINTS.index(f.target), column:column + 1].reshape(())
