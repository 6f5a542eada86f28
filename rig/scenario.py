"""Scenarios: a TOML file that says which crane, where the tool centre starts, and what the operator does.

A path scenario gives `[path]` legs relative to the start (`[dx, dy]`, or
`[dx, dy, speed]` for a leg at its own speed), a speed and a pause at each
corner; the operator commands each leg as a velocity step (as in the thesis's
tests; `operator = "seek"`: until the tool reaches the leg's end) and stops
between legs. `[plant]` says how the run's crane differs from its data sheet
(`rig/plant/as_built.py`), `valve_store` where the valves' committed sets are,
`controller_model` what identification wrote for the controller, `[controller]`
its gains. A step scenario adds `[steps]`: at the start
and after every leg the operator switches to manual mode and steps one joint's
lever (up, rest, down, rest), for the residual oscillation after each release;
`[[levers]]` segments (`seconds` and a lever % per joint) are played in manual mode before the path.
`[bounds]` gives the pass limits of the metrics; `[[faults]]` and `[[expect]]`
what goes wrong and how the crane must react (`rig/faults/spec.py`). Any key may be overridden
with `key=value` (dotted for tables), e.g. `load_kg=200` or
`path.speed_m_s=0.2`. A bundled scenario is named without `.toml`; anything
else is read as a path.
"""

from __future__ import annotations

import inspect
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from enum import IntEnum
from pathlib import Path

from cranehil.config import Config, ConfigError, resolve_named
from cranehil.dbc.codec import bus_codecs
from cranehil.dbc.vocabulary import ProgramChoice, Strategy
from cranehil.model.crane import JOINTS, CraneSpec, load_crane
from cranehil.model.identified import load_identified
from cranehil.rig.faults.spec import Expectation, Fault, read_expectations, read_faults
from cranehil.rig.operator.bundled import SCENARIO_DIR
from cranehil.rig.operator.path_metrics import METRIC_KEYS, MIN_LEG_PROGRESS
from cranehil.rig.plant.as_built import AsBuilt, as_built
from cranehil.runtime.node_class import node_class

from .reach import first_unreachable, reachable

SEEK_TIMEOUT = 3.0   # a sought leg that takes this many times its scripted time is given up
SEED_MAX = 2**32 - 1
STATIC_TEST_FACTOR = 1.25   # EN 12999: a loader crane's static test load is 1.25 times its rated load


@dataclass(frozen=True)
class Segment:
    vx_m_s: float
    vy_m_s: float
    duration_s: float
    lever: tuple[tuple[str, float], ...] | None = None   # manual mode: (joint, lever %) each; None: coordinated
    settling: bool = False                   # a rest after a lever step: the residual oscillation is measured
    leg: int | None = None                   # a path leg: its index (from waypoint `leg` to `leg + 1`)


@dataclass(frozen=True)
class Steps:
    joint: str
    lever_pct: float
    move_s: float
    rest_s: float


def read_from(*keys: str) -> dict[str, tuple[str, ...]]:
    """A field's metadata: the top-level keys of a scenario file it is read from (none: worked out, not read)."""
    return {"keys": keys}


@dataclass(frozen=True)
class Scenario:
    """A whole run as its file describes it. Each field says which of the file's keys it is read from
    (`SCENARIO_KEYS`, the keys a file may have, are those)."""

    name: str = field(metadata=read_from("name", "description"))
    source: str = field(metadata=read_from())
    crane: CraneSpec = field(metadata=read_from("crane"))
    seed: int = field(metadata=read_from("seed"))
    shoulder_rad: float = field(metadata=read_from("shoulder_deg"))
    start_xy: tuple[float, float] = field(metadata=read_from("start"))
    load_kg: float = field(metadata=read_from("load_kg"))
    # default: on where the crane file's [controller] says the crane has what it needs (`CraneSpec`)
    deflection_compensation: bool = field(metadata=read_from("deflection_compensation"))
    strategy: int = field(metadata=read_from("strategy"))              # a `Strategy`
    thumbwheel_pct: float = field(metadata=read_from("thumbwheel_pct"))
    valve_program: int = field(metadata=read_from("valve_program"))    # a `ProgramChoice`
    gain_scheduling: bool = field(metadata=read_from("gain_scheduling"))
    lead_in_s: float = field(metadata=read_from("lead_in_s"))
    settle_s: float = field(metadata=read_from("settle_s"))
    segments: list[Segment] = field(metadata=read_from("path", "steps", "levers"))
    waypoints: list[tuple[float, float]] = field(metadata=read_from("path"))
    steps: Steps | None = field(metadata=read_from("steps"))
    bounds: dict[str, float] = field(metadata=read_from("bounds"))
    text: str = field(metadata=read_from())
    # the --set assignments applied on top of `text`
    overrides: tuple[str, ...] = field(default=(), metadata=read_from())
    # the controller's keyword arguments
    controller: dict[str, float | bool] = field(default_factory=dict,
                                                metadata=read_from("controller", "controller_model"))
    # `package.module:Class` of a node in the controller's place
    controller_node: str | None = field(default=None, metadata=read_from("controller_node"))
    # how the run's crane differs from the data sheet
    plant: AsBuilt = field(default_factory=AsBuilt, metadata=read_from("plant"))
    # the folder whose committed parameter sets the emulated valves load
    valve_store: Path | None = field(default=None, metadata=read_from("valve_store"))
    # "timed" velocity steps (the thesis's tests) or "seek" each leg's end
    operator: str = field(default="timed", metadata=read_from("operator"))
    faults: tuple[Fault, ...] = field(default=(), metadata=read_from("faults"))   # what goes wrong during the run
    expectations: tuple[Expectation, ...] = field(default=(), metadata=read_from("expect"))   # how the crane reacts

    def deadman_released(self, now: float) -> bool:
        """Whether a `deadman_release` fault has the operator's dead-man let go at `now`."""
        return any(f.kind == "deadman_release" and f.active(now) for f in self.faults)

    @property
    def duration_s(self) -> float:
        """The run's length (s); with the seeking operator the longest it can take (every leg given up)."""
        if self.operator == "seek":
            return self.lead_in_s + sum(s.duration_s * (SEEK_TIMEOUT if s.leg is not None else 1.0)
                                        for s in self.segments) + self.settle_s
        return self.lead_in_s + sum(s.duration_s for s in self.segments) + self.settle_s


SCENARIO_KEYS = frozenset(key for f in fields(Scenario) for key in f.metadata["keys"])   # a file's top-level keys


def apply_override(data: dict, assignment: str) -> None:
    """`key=value` (dotted keys into tables, the value as TOML or else a string) into `data`."""
    key, sep, raw = assignment.partition("=")
    if not sep or not key:
        raise ConfigError(f"override {assignment!r} must look like key=value")
    if "" in key.split("."):
        raise ConfigError(f"override {assignment!r}: the key {key!r} has an empty name in it (a dotted key is "
                          "table.key, e.g. path.speed_m_s)")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    *parents, leaf = key.split(".")
    node = data
    for p in parents:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise ConfigError(f"override {assignment!r}: {p} is not a table")
    node[leaf] = value


def _step_group(steps: Steps) -> list[Segment]:
    joint, pct = steps.joint, steps.lever_pct
    return [Segment(0.0, 0.0, steps.move_s, ((joint, pct),)), Segment(0.0, 0.0, steps.rest_s, ((joint, 0.0),), True),
            Segment(0.0, 0.0, steps.move_s, ((joint, -pct),)), Segment(0.0, 0.0, steps.rest_s, ((joint, 0.0),), True)]


def _lever_program(cfg: Config) -> list[Segment]:
    """`[[levers]]`: manual segments played first, each `seconds` long with a lever % per joint named (the
    others at 0) and `settling = true` for a rest whose residual oscillation is measured."""
    if "levers" not in cfg:
        return []
    out = []
    for i, entry in enumerate(cfg.get("levers", list)):
        if not isinstance(entry, dict):
            raise ConfigError(f"{cfg.source}: [[levers]] entry {i + 1} must be a table")
        seg = Config(entry, cfg.source, f"levers[{i + 1}]")
        seg.check_known({"seconds", "settling", *JOINTS})
        levers = tuple((j, seg.number(j, minimum=-100.0, maximum=100.0)) for j in JOINTS if j in entry)
        out.append(Segment(0.0, 0.0, seg.number("seconds", minimum=0.01), levers,
                           bool(seg.get("settling", bool, False))))
    return out


def _steps(cfg: Config) -> Steps | None:
    if "steps" not in cfg.keys():  # noqa: SIM118 - Config is not a dict
        return None
    st = cfg.section("steps")
    st.check_known({"joint", "lever_pct", "move_s", "rest_s"})
    joint = st.get("joint", str)
    if joint not in JOINTS:
        raise ConfigError(f"{st.source}: [steps] key 'joint' must be slew, shoulder, elbow or extension, got {joint!r}")
    return Steps(joint, st.number("lever_pct", minimum=1.0, maximum=100.0), st.number("move_s", minimum=0.1),
                 st.number("rest_s", minimum=0.5))


def _segments(path: Config, steps: Steps | None) -> tuple[list[Segment], list[tuple[float, float]]]:
    path.check_known({"speed_m_s", "pause_s", "legs_m", "hold_s"})
    speed = path.number("speed_m_s", minimum=1e-4, maximum=1.0)
    pause = path.number("pause_s", minimum=0.0)
    legs = path.get("legs_m", list)
    hold = path.number("hold_s", 0.0, minimum=0.0)
    if hold:  # no tool-centre motion, only time (the manual-shoulder test), after the lever steps if any
        return [*(_step_group(steps) if steps else []), Segment(0.0, 0.0, hold)], [(0.0, 0.0)]
    if not legs:
        raise ConfigError(f"{path.source}: [{path.path}] key 'legs_m': a path needs at least one leg "
                          "(or hold_s for none)")
    segments, points = (_step_group(steps) if steps else []), [(0.0, 0.0)]
    for leg in legs:
        if not (isinstance(leg, list) and len(leg) in (2, 3) and all(isinstance(v, int | float) for v in leg)
                and all(math.isfinite(v) for v in leg) and (len(leg) == 2 or 0 < leg[2] <= 1.0)):
            raise ConfigError(f"{path.source}: [{path.path}] legs_m entries must be [dx, dy] or [dx, dy, speed_m_s] "
                              f"(speed in (0, 1]), got {leg!r}")
        dx, dy = float(leg[0]), float(leg[1])
        v = float(leg[2]) if len(leg) == 3 else speed
        length = math.hypot(dx, dy)
        if length == 0:
            raise ConfigError(f"{path.source}: [{path.path}] a leg of zero length")
        segments.append(Segment(v * dx / length, v * dy / length, length / v, leg=len(points) - 1))
        if pause:
            segments.append(Segment(0.0, 0.0, pause))
        if steps:
            segments.extend(_step_group(steps))
        points.append((points[-1][0] + dx, points[-1][1] + dy))
    return segments, points


STRATEGIES = tuple(s.name for s in Strategy)
VALVE_PROGRAMS = tuple(p.name for p in ProgramChoice if p is not ProgramChoice.NotAvailable)


def _choice(cfg: Config, key: str, table: type[IntEnum], names: tuple[str, ...], default: str) -> int:
    """The member of `table` that `key` names, one of `names`."""
    name = cfg.get(key, str, default)
    if name not in names:
        raise ConfigError(f"{cfg.source}: key '{key}' must be one of {', '.join(names)}, got {name!r}")
    return table[name]


CONTROLLER_KEYS = ("kp_per_s", "ki_per_s2", "kp_per_s_per_hz", "max_accel_m_s2")


def _controller(cfg: Config) -> dict[str, float | bool]:
    """The optional `[controller]` table: cranehil's controller's (`controller_table`), or with `controller_node`
    the class's keyword arguments (`node_arguments`)."""
    if "controller" not in cfg:
        return {}
    table = cfg.section("controller")
    return node_arguments(table) if "controller_node" in cfg.data else controller_table(table)


def node_arguments(table: Config) -> dict[str, float | bool]:
    """A `[controller]` table for a `controller_node` class: numbers or true/false, its signature checks the names."""
    return {k: table.get(k, bool) if isinstance(table.data[k], bool) else table.number(k, finite=False)
            for k in table.keys()}  # noqa: SIM118 - Config is not a dict


def controller_table(table: Config) -> dict[str, float | bool]:
    """A `[controller]` table (a scenario's, or `cranehil resim --controller`'s options): position-loop gains (1/s,
    1/s², 1/(s·Hz); inf for fixed gains), the acceleration cap (m/s²) and `flow_sharing` (default true; false
    only to compare, Münzer app. E), as the controller's keyword arguments."""
    table.check_known({*CONTROLLER_KEYS, "flow_sharing"})
    out: dict[str, float | bool] = {k: table.number(k, minimum=0.0, finite=False)   # inf: fixed gains
                                    for k in table.keys() if k != "flow_sharing"}  # noqa: SIM118
    nan = next((k for k, v in out.items() if math.isnan(v)), None)
    if nan is not None:
        raise ConfigError(f"{table.source}: [{table.path}] key '{nan}' is NaN")
    if out.get("max_accel_m_s2", 1.0) <= 0.0:
        raise ConfigError(f"{table.source}: [{table.path}] key 'max_accel_m_s2' must be above 0 m/s²")
    if "flow_sharing" in table:
        out["flow_sharing"] = table.get("flow_sharing", bool)
    return out


def load_scenario(name_or_path: str, overrides: list[str] | None = None) -> Scenario:
    path = resolve_named(name_or_path, SCENARIO_DIR, "scenario")
    return _scenario(Config.load(path), Path(path).read_text(), overrides)


def scenario_from_text(text: str, source: str, overrides: list[str] | None = None,
                       crane_loader: Callable[[str], CraneSpec] = load_crane) -> Scenario:
    """A scenario from its TOML text (a recording's attachment); `source` names it in errors. `crane_loader`
    turns the scenario's `crane` key into the crane (a recording's loader reads the crane file it carries)."""
    return _scenario(Config.parse(text, source), text, overrides, crane_loader)


def _scenario(base: Config, text: str, overrides: list[str] | None,
              crane_loader: Callable[[str], CraneSpec] = load_crane) -> Scenario:
    path = base.source
    data = base.data
    for assignment in overrides or []:
        apply_override(data, assignment)
    cfg = Config(data, str(path))
    cfg.check_known(SCENARIO_KEYS)
    seed = _seed(cfg)
    start = cfg.section("start")
    start.check_known({"x_m", "y_m"})
    steps = _steps(cfg)
    segments, rel = _segments(cfg.section("path"), steps)
    segments = [*_lever_program(cfg), *segments]
    x0, y0 = start.number("x_m"), start.number("y_m")
    bounds_cfg = cfg.section("bounds") if "bounds" in cfg else None   # a fault case may judge by [[expect]] alone
    crane = crane_loader(cfg.get("crane", str))
    _check_reach(cfg, crane, [(x0 + dx, y0 + dy) for dx, dy in rel])
    faults = read_faults(cfg, bus_codecs(), crane)
    controller = {**_controller(cfg), **_identified(cfg)}
    scenario = Scenario(
        name=cfg.get("name", str),
        source=str(path),
        crane=crane,
        seed=seed,
        shoulder_rad=_shoulder(cfg, crane),
        start_xy=(x0, y0),
        load_kg=_load(cfg, crane),
        deflection_compensation=cfg.get("deflection_compensation", bool, crane.deflection_compensation),
        strategy=_choice(cfg, "strategy", Strategy, STRATEGIES, Strategy.ElbowExtension.name),
        thumbwheel_pct=cfg.number("thumbwheel_pct", 0.0, minimum=-100.0, maximum=100.0),
        valve_program=_choice(cfg, "valve_program", ProgramChoice, VALVE_PROGRAMS, ProgramChoice.Factory.name),
        gain_scheduling=cfg.get("gain_scheduling", bool, crane.damping_schedule),
        lead_in_s=cfg.number("lead_in_s", 1.0, minimum=0.0),
        settle_s=cfg.number("settle_s", 2.0, minimum=0.0),
        segments=segments,
        waypoints=[(x0 + dx, y0 + dy) for dx, dy in rel],
        steps=steps,
        bounds={**({} if faults else _default_bounds(segments)), **_bounds(bounds_cfg)},   # a fault stops the crane
        text=text,
        overrides=tuple(overrides or ()),
        controller=controller,
        controller_node=_controller_node(cfg, controller),
        plant=as_built(cfg.section("plant") if "plant" in cfg else None, seed),
        valve_store=_valve_store(cfg),
        operator=_operator(cfg),
        faults=faults,
        expectations=read_expectations(cfg, faults, crane),
    )
    _check_deviation_has_a_path(scenario, cfg.section("path"))
    late = [f.index for f in faults if f.at_s > scenario.duration_s]
    if late:
        raise ConfigError(f"{path}: [faults[{late[0]}]] key 'at_s': after the run's end "
                          f"({scenario.duration_s:.1f} s)")
    return scenario


def _check_deviation_has_a_path(scenario: Scenario, path: Config) -> None:
    """`path_deviation_max_m` measures from the planned path: a scenario whose operator moves the crane by lever
    steps, or holds it, has none to measure from (the steps would count as deviation)."""
    no_legs = scenario.steps is not None or path.number("hold_s", 0.0) > 0
    if no_legs and any(e.check == "path_deviation_max_m" for e in scenario.expectations):
        raise ConfigError(f"{scenario.source}: [[expect]] path_deviation_max_m needs a path of legs to measure from; "
                          "with [steps] or [path] hold_s use tool_excursion_max_m")


OPERATORS = ("timed", "seek")


def _controller_node(cfg: Config, arguments: dict[str, float | bool]) -> str | None:
    """The class that takes the controller's place (`package.module:Class`, made as cranehil's controller is: the
    crane's data sheet, the codecs, `arguments` as keywords), checked now: it imports, and takes them."""
    if "controller_node" not in cfg.data:
        return None
    ref = cfg.get("controller_node", str)
    try:
        inspect.signature(node_class(ref)).bind(None, None, **arguments)
    except ValueError as exc:
        raise ConfigError(f"{cfg.source}: key 'controller_node': {exc}") from None
    except TypeError as exc:
        raise ConfigError(f"{cfg.source}: key 'controller_node': {ref} does not take the [controller] keys "
                          f"{sorted(arguments)}: {exc}") from None
    return ref


def _seed(cfg: Config) -> int:
    seed = cfg.data.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        raise ConfigError(f"{cfg.source}: key 'seed' must be a whole number in 0..{SEED_MAX}, got {seed!r}")
    return seed


def _load(cfg: Config, crane: CraneSpec) -> float:
    """The payload (kg): at most the static test load of the crane's rating."""
    load = cfg.number("load_kg", 0.0, minimum=0.0)
    check_load(load, crane, f"{cfg.source}: key 'load_kg'")
    return load


def check_load(load_kg: float, crane: CraneSpec, what: str) -> None:
    """Refuse a payload below 0 or above what `crane` may lift (the static test load of its rating), as a
    scenario's `load_kg` is; `what` names the key or option in the error."""
    limit = STATIC_TEST_FACTOR * crane.rated_load_kg
    if not load_kg >= 0.0:
        raise ConfigError(f"{what} = {load_kg:g} kg: a load is 0 kg or more")
    if load_kg > limit:
        raise ConfigError(f"{what} = {load_kg:g} kg is above what {crane.name} may lift: rated "
                          f"{crane.rated_load_kg:g} kg, {limit:g} kg in a static test "
                          f"(x{STATIC_TEST_FACTOR}, EN 12999)")


def check_joint(crane: CraneSpec, joint: str, value: float, what: str) -> None:
    """Refuse a start `value` of `joint` (degrees for an angle, metres for the extension) outside that joint's
    range on `crane`; `what` names the key or option in the error."""
    spec = crane.joint(joint)
    metres = joint == "extension"
    if not spec.minimum <= (value if metres else math.radians(value)) <= spec.maximum:   # NaN too
        unit = " m" if metres else "°"
        low, high = (spec.minimum, spec.maximum) if metres else map(math.degrees, (spec.minimum, spec.maximum))
        raise ConfigError(f"{what} = {value:g}{unit} is outside the {joint}'s range on {crane.name}: "
                          f"{low:.4g}{unit} to {high:.4g}{unit}")


def _shoulder(cfg: Config, crane: CraneSpec) -> float:
    """The shoulder's start angle (rad) from `shoulder_deg`, within the crane's shoulder range (a crane without
    telescope takes both angles from the start point instead)."""
    degrees = cfg.number("shoulder_deg")
    if not crane.joint("extension").locked:
        check_joint(crane, "shoulder", degrees, f"{cfg.source}: key 'shoulder_deg'")
    return math.radians(degrees)


def _bounds(table: Config | None) -> dict[str, float]:
    if table is None:
        return {}
    unknown = sorted(set(table.keys()) - set(METRIC_KEYS))
    if unknown:
        raise ConfigError(f"{table.source}: [bounds] unknown metric(s): {', '.join(unknown)} "
                          f"(bounds may limit {', '.join(METRIC_KEYS)})")
    return {k: table.number(k, minimum=0.0) for k in table.keys()}  # noqa: SIM118 - Config is not a dict


def _check_reach(cfg: Config, crane: CraneSpec, waypoints: list[tuple[float, float]]) -> None:
    """Every point of the path (start included) within a pose the joints' ranges allow."""
    if not reachable(crane, *waypoints[0]):
        raise ConfigError(f"{cfg.source}: [start] ({waypoints[0][0]:.2f}, {waypoints[0][1]:.2f}) m is out of the "
                          f"reach of {crane.name}: no pose within its joints' ranges puts the tool centre there")
    out = first_unreachable(crane, waypoints) if len(waypoints) > 1 else None
    if out is not None:
        leg, x, y = out
        raise ConfigError(f"{cfg.source}: [path] legs_m[{leg}] leaves the reach of {crane.name} at "
                          f"({x:.2f}, {y:.2f}) m: no pose within its joints' ranges puts the tool centre there")


def _identified(cfg: Config) -> dict[str, float]:
    """What identification wrote for the controller's model (`cranehil identify --write-model`), if named."""
    if "controller_model" not in cfg:
        return {}
    return {"frequency_scale": load_identified(Path(cfg.get("controller_model", str))).frequency_scale}


def _valve_store(cfg: Config) -> Path | None:
    if "valve_store" not in cfg:
        return None
    store = Path(cfg.get("valve_store", str))
    if not store.is_dir():
        raise ConfigError(f"{cfg.source}: key 'valve_store': no folder {store} (`cranehil calibrate flow --store` "
                          "makes one)")
    return store


def _default_bounds(segments: list[Segment]) -> dict[str, float]:
    """What every path scenario must meet, whatever its own bounds: each leg covered to at least 90 %."""
    return {"leg_shortfall_max": 1.0 - MIN_LEG_PROGRESS} if any(s.leg is not None for s in segments) else {}


def _operator(cfg: Config) -> str:
    name = cfg.get("operator", str, "timed")
    if name not in OPERATORS:
        raise ConfigError(f"{cfg.source}: key 'operator' must be one of {', '.join(OPERATORS)}, got {name!r}")
    return name
