"""What a finished run says to the user who ran it: the controller's features that were on, the ways the crane as
built differs from its data sheet that matter, which valve sets were loaded, every metric (its unit, its bound's
verdict, and what it measures; inf and NaN explained), the expectations, and hints where a result has a known
cause."""

from __future__ import annotations

import math

from cranehil.dbc.vocabulary import ProgramChoice, Strategy
from cranehil.model.crane import JOINTS
from cranehil.rig.operator.path_metrics import METRICS, MIN_LEG_PROGRESS
from cranehil.rig.scenario import Scenario
from cranehil.rig.valve_store import stored_sets

MATTERS = 0.05   # a deviation from the data sheet shown when it is this large (a fraction)
HEAVY_KG = 200.0  # from this load on the structure's lowest mode is slow enough to need the scheduled damping


def features(scenario: Scenario) -> str:
    """The controller's features, on or off, as the run had them."""
    program = ProgramChoice(scenario.valve_program).name
    return (f"controller: gain scheduling {'on' if scenario.gain_scheduling else 'off'}, deflection compensation "
            f"{'on' if scenario.deflection_compensation else 'off'}, strategy {Strategy(scenario.strategy).name}, "
            f"valves on the {program} program")


def deviations(scenario: Scenario) -> str:
    """The crane as built: its deviations from the data sheet of at least `MATTERS`, largest first."""
    built = scenario.plant
    found = [(f"{j} valve flow", built.valves[j].flow_scale) for j in JOINTS]
    found += [(f"{j} valve dead-band", built.valves[j].deadband_scale) for j in JOINTS]
    found += [("pump flow", built.pump_flow_scale)]
    found += [(key.removesuffix("_scale").replace("_", " "), v) for key, v in built.structure.items()]
    shown = sorted(((what, v - 1.0) for what, v in found if abs(v - 1.0) >= MATTERS), key=lambda x: -abs(x[1]))
    head = f"crane as built (seed {scenario.seed}, tolerance {built.tolerance:g})"
    if not shown:
        return f"{head}: within {100 * MATTERS:.0f} % of its data sheet everywhere"
    return f"{head}: " + ", ".join(f"{what} {100 * d:+.1f} %" for what, d in shown) + \
        f" (the rest within {100 * MATTERS:.0f} %)"


def valves(scenario: Scenario) -> list[str]:
    """Which sets the valves loaded."""
    if scenario.valve_store is None:
        return ["valves: the data sheet's flow characteristic (no valve_store)"]
    sets = stored_sets(scenario.valve_store, {j: scenario.crane.joint(j).valve_number for j in JOINTS},
                       scenario.crane, scenario.name, scenario.seed, scenario.plant.as_dict())
    loaded = {s.joint for s in sets}
    lines = [f"valve store {scenario.valve_store}:"] + [f"  {s.describe()}" for s in sets]
    lines += [f"  {j}: no set in the store, the data sheet's characteristic" for j in JOINTS if j not in loaded]
    return lines


def metric_line(key: str, value: float, bound: float | None, passed: bool | None) -> str:
    unit, meaning, when_inf = METRICS.get(key, ("", "", ""))
    if math.isnan(value):
        shown, meaning = "n/a", f"{meaning} (not measured in this run)"
    elif math.isinf(value):
        shown, meaning = "inf", f"{meaning}; inf: {when_inf or 'never reached'}"
    else:
        shown = f"{value:.4g} {unit if unit != '1' else ''}".rstrip()
    verdict = f"bound {bound:g}" if bound is not None else ""
    word = ("pass" if passed else "FAIL") if bound is not None else ""
    return f"  {key:26s} {shown:16s} {verdict:13s} {word:4s}  {meaning}".rstrip()


def hints(scenario: Scenario, result: dict) -> list[str]:
    """Known causes of a result, with what to try."""
    out = []
    shortfall = result.get("leg_shortfall_max", math.nan)
    if shortfall > 1.0 - MIN_LEG_PROGRESS:
        out.append(f"hint: a leg fell {100 * shortfall:.0f} % short: the crane could not cover it in the time the "
                   "timed operator gives it (the pump's flow shared among the joints, or a stall); "
                   'operator = "seek" drives each leg to its end')
    failed = [k for k, ok in result["passed"].items() if not ok and k.startswith(("path_error", "tracking_error"))]
    if failed and scenario.load_kg >= HEAVY_KG and not scenario.gain_scheduling:
        out.append(f"hint: with {scenario.load_kg:g} kg the boom's lowest mode is slow and rings; the scheduled "
                   "damping (--set gain_scheduling=true) damps it")
    return out


def report(scenario: Scenario, result: dict) -> list[str]:
    """The whole text report of a run (without its recording's path)."""
    lines = [f"scenario {result['scenario']} (seed {result['seed']}): {result['sim_time_s']:.2f} s simulated "
             f"in {result['wall_time_s']:.2f} s ({result['sim_time_s'] / max(result['wall_time_s'], 1e-9):.1f}x)",
             features(scenario), deviations(scenario), *valves(scenario), "metrics:"]
    for key in [*(k for k in METRICS if k in result or k in scenario.bounds),
                *(k for k in scenario.bounds if k not in METRICS)]:   # a bound the run did not measure fails: shown
        bound = scenario.bounds.get(key)
        lines.append(metric_line(key, result.get(key, math.nan), bound,
                                 result["passed"].get(key) if bound is not None else None))
    lines += [f"  {v['expectation']}: {v['measured']:.4g} {v['unit']}  {'pass' if v['passed'] else 'FAIL'}"
              for v in result.get("expectations", [])]
    lines += hints(scenario, result)
    lines.append(f"frames: machine {result['frames']['machine']}, rig {result['frames']['rig']}")
    return lines
