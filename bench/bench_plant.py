"""The plant alone at its real step, hmf680, in simulated seconds per wall second (goal >= 200x).

Lowering and raising with all four valves moving, 400 kg, 10 ms rig ticks of
50 compiled steps of 0.2 ms. The baseline in the same run is the plant held
still (valves closed), to show what moving flows and the supply solver cost.
The whole rig's figure is `python -m bench rig`.
"""

import time

from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.rig.plant.crane_plant import CranePlant

SIM_S = 60.0
POSE = {"slew": 0.0, "shoulder": 0.4, "elbow": -0.9, "extension": 4.0}


def _run(crane, moving: bool) -> float:
    plant = CranePlant(crane, load_kg=400)
    plant.reset(POSE)
    plant.advance({})  # compile (cached on disk after the first run)
    ticks = round(SIM_S / plant.tick_s)
    t0 = time.perf_counter()
    for k in range(ticks):
        phase = (k // 300) % 2
        refs = {"slew": 0.3, "shoulder": 0.5, "elbow": 0.6, "extension": 0.5} if moving else {}
        if moving and phase:
            refs = {j: -v for j, v in refs.items()}
        plant.advance(refs)
    return time.perf_counter() - t0


def main() -> None:
    crane = load_crane(CRANE_DIR / "hmf680.toml")
    moving = _run(crane, True)
    still = _run(crane, False)
    per_step_us = moving / (SIM_S / 2e-4) * 1e6
    print(f"plant alone, hmf680, 0.2 ms steps: {SIM_S / moving:6.0f}x real time moving ({per_step_us:.2f} us/step), "
          f"{SIM_S / still:6.0f}x held still; moving / still cost {moving / still:.2f}")
