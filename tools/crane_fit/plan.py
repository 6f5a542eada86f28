"""`cranehil fit --plan`: the experiment a fit needs, as a scenario the emulated and a real crane both run.

In manual mode (lever % of a section's rated flow), at each configuration: per joint a staircase of lever
levels up through the dead-band to full flow, each level held long enough to reach a steady speed, then a
rest after the release (the structure rings: its frequency and damping), then the same the other way, which
brings the joint back; and all three boom levers at once past the pump's flow (the pump's limit), and back.
Between configurations the extension is run out. The start (shoulder 25°, elbow about −70°, extension about
3.5 m) leaves each staircase room to its end stops at both configurations. The valves' active damping and
the deflection compensation are off: the ringing is the structure's own, and a hold's spool position is the
lever's alone.
"""

from __future__ import annotations

from cranehil.model.crane import CraneSpec

LEVELS_PCT = (1, 2, 3, 5, 8, 12, 18, 30, 50, 75, 100)   # dense past the dead-band's edge, then up to full flow
HOLD_S = 1.0          # each level: the lever ramp and the valve's delay, then a steady speed ...
LOW_HOLD_S = 2.0      # ... and longer for the slow levels, whose speed the ringing of the step before blurs most
LOW_PCT = 12
REST_S = 4.0          # after a release: the ringing, several periods at the lowest frequency
SATURATE_S = 2.0      # all boom levers at full flow: more than the pump delivers
JOINT_ORDER = ("shoulder", "elbow", "extension", "slew")
EXTENSION_MOVES_S = (0.0, 12.0)   # run the extension out this long before each configuration's tests


def plan_text(crane: CraneSpec, crane_ref: str, load_kg: float = 0.0) -> str:
    """The plan's scenario for `crane` (written `crane = crane_ref`), with `load_kg` at the tool, a configuration
    after each of `EXTENSION_MOVES_S` (s of the extension running out first)."""
    lines = [f'# The fit experiment for {crane.name}: `cranehil run` it (or `cranehil up --emulate operator,recorder`',
             '# on a real crane), then `cranehil fit` its recording.',
             'name = "fit-plan"',
             f'description = "Lever staircases, releases and a pump-limit test on {crane.name} (cranehil fit)"',
             f'crane = "{crane_ref}"', 'seed = 1', 'shoulder_deg = 25.0', f'load_kg = {load_kg:g}',
             'gain_scheduling = false', 'deflection_compensation = false', 'lead_in_s = 1.0', 'settle_s = 1.0',
             '', '[start]', 'x_m = 5.4', 'y_m = -1.1', '', '[path]', 'speed_m_s = 0.1', 'pause_s = 0.0', 'hold_s = 1.0',
             'legs_m = []']
    for move_s in EXTENSION_MOVES_S:
        if move_s:
            lines += _segment(move_s, {"extension": 100.0}) + _segment(REST_S, {}, settling=True)
        for joint in JOINT_ORDER:
            lines += _staircase(joint, 1.0) + _staircase(joint, -1.0)
        lines += _pump_test(1.0) + _pump_test(-1.0)
    return "\n".join(lines) + "\n"


def _staircase(joint: str, sign: float) -> list[str]:
    out = []
    for pct in LEVELS_PCT:
        out += _segment(LOW_HOLD_S if pct <= LOW_PCT else HOLD_S, {joint: sign * pct})
    return out + _segment(REST_S, {}, settling=True)


def _pump_test(sign: float) -> list[str]:
    levers = {"shoulder": sign * 100.0, "elbow": -sign * 100.0, "extension": sign * 100.0}
    return _segment(SATURATE_S, levers) + _segment(REST_S, {}, settling=True)


def _segment(seconds: float, levers: dict[str, float], settling: bool = False) -> list[str]:
    out = ["", "[[levers]]", f"seconds = {seconds:g}"]
    out += [f"{joint} = {pct:g}" for joint, pct in levers.items()]
    return out + (["settling = true"] if settling else [])
