"""A scenario's `[[faults]]` and `[[expect]]` tables: read, checked against the DBC and the crane, before a run.

    [[faults]]
    kind = "sensor_stuck"   # see KINDS
    target = "ElbowAngle"   # a DBC message or Message.Signal, a joint or valve, or a node, as the kind needs
    at_s = 6.0
    for_s = 2.0             # optional; default: to the end of the run
    value = 0.3             # kind-specific keys (SI units, as the DBC's signals)

    [[expect]]
    after = 0               # index into [[faults]]; omit to time from the run's start
    within_s = 0.3          # optional; default: to the end of the run
    controller_mode = "Fault"   # and/or: valve_state = "FailSafe" (with target), dm1_spn = N,
                                # motion_stops = true, tool_excursion_max_m = 0.05 (a fault at rest),
                                # tool_excursion_min_m = 0.03 (the fault moved it), path_deviation_max_m = 0.05
                                # (a fault in motion: off the planned path), recovers = true

Every mistake names the table and key (`faults[2]: key 'probability' ...`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cranehil.config import Config, ConfigError
from cranehil.dbc.codec import Codec
from cranehil.dbc.vocabulary import ControllerMode, ValveMode
from cranehil.model.crane import JOINTS, CraneSpec

EPS = 1e-9   # s: times closer than this are the same tick
SENSOR_SENDERS = ("SlewSensor", "ShoulderSensor", "ElbowSensor", "LengthSensor", "StrainSensor", "PressureSensor")
RIG_NODES = ("Controller", "Operator", "Valve0", "Valve1", "Valve2", "Valve3")   # their own nodes on the machine bus
BUS_NODES = (*RIG_NODES, *SENSOR_SENDERS)   # every sender: the sensors are emulated inside the plant


@dataclass(frozen=True)
class Param:
    default: float | str | None   # None: required
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()  # a string parameter's allowed values
    integer: bool = False
    unit: str = ""        # "1": a plain number; SIGNAL_UNIT: the target signal's own (rad, m, µm/m, Pa)
    meaning: str = ""


@dataclass(frozen=True)
class Kind:
    # what `target` names: signal (Message.Signal a sensor sends), analog (a valve's analog input), sensor_message,
    # valve (a joint or ValveN), joint (with a cylinder), message (machine bus), message_or_node, node, none
    target: str
    params: dict[str, Param] = field(default_factory=dict)
    lasting: bool = True   # False: happens at at_s (a restart, a load falling off), `for_s` means nothing
    meaning: str = ""


SIGNAL_UNIT = "the signal's unit"   # a sensor fault's value is in its target signal's DBC unit (SI)
TARGETS = {   # what `target` names, by Kind.target
    "signal": "a sensor's signal, `Message.Signal` (or the message of a one-signal sensor): e.g. `ElbowAngle`",
    "analog": "a valve's analog input on the rig bus: `ValveInputs_N.AnalogInput1` or `AnalogInput2`",
    "sensor_message": "a CAN sensor's message: e.g. `SlewAngle`, `BeamStrain`",
    "valve": "a joint (`slew`, `shoulder`, `elbow`, `extension`) or its valve (`Valve0`..`Valve3`)",
    "joint": "a joint with a cylinder: `shoulder`, `elbow`, `extension`",
    "message": "a machine-bus message of the DBC (its identifier is what the babbler floods with)",
    "message_or_node": "a machine-bus message (its frames, whoever sends them) or a node (every frame it sends)",
    "node": "a node on the machine bus: " + ", ".join(f"`{n}`" for n in RIG_NODES),
    "none": "none (leave `target` out)",
}
PROBABILITY = Param(1.0, 0.0, 1.0, unit="1", meaning="the chance that each frame is hit, 0 to 1")

KINDS: dict[str, Kind] = {
    # sensors and the analog path (the plant's side of the wire)
    "sensor_stuck": Kind("signal", {"value": Param(math.nan, unit=SIGNAL_UNIT, meaning=(
        "the value it sticks at; left out: the value at the fault's start"))},
        meaning="the sensor sends one value, its counter and status still fine"),
    "sensor_offset": Kind("signal", {"value": Param(None, unit=SIGNAL_UNIT, meaning="added to every reading")},
                          meaning="a sensor mounted or zeroed wrong: a constant error"),
    "sensor_drift": Kind("signal", {"rate_per_s": Param(None, unit=f"{SIGNAL_UNIT} per s", meaning=(
        "how fast the error grows (rad/s for an angle, m/s for a length)"))},
        meaning="an error growing linearly from the fault's start"),
    "sensor_noise": Kind("signal", {"std": Param(None, 0.0, unit=SIGNAL_UNIT, meaning=(
        "standard deviation of the Gaussian noise added to each reading (seeded by the run)"))},
        meaning="a noisy sensor"),
    "wire_break": Kind("analog", {"volts": Param(0.0, 0.0, 5.0, unit="V", meaning=(
        "what the input reads with its wire open: the pull-down's voltage"))},
        meaning="a valve's analog input wire is cut"),   # open circuit: the input's pull-down
    "sensor_silent": Kind("sensor_message", meaning="the sensor sends nothing"),
    # the valves
    "valve_silent": Kind("valve", meaning="the valve is dead: no power, nothing sent or heard on either bus, its "
                                          "spool centred by its spring; it boots when the fault ends"),
    "spool_stuck": Kind("valve", meaning="the spool sticks where it is, whatever the valve commands"),
    "spool_slow": Kind("valve", {"tau_s": Param(0.5, 0.01, 60.0, unit="s", meaning=(
        "the spool's time constant while the fault lasts"))}, meaning="a sluggish spool (dirt, cold oil)"),
    "valve_reset": Kind("valve", {"boot_s": Param(0.2, 0.0, 10.0, unit="s", meaning=(
        "how long it is silent while it boots"))}, lasting=False,
        meaning="the valve restarts at at_s and comes back with an address claim and its committed parameters"),
    # the machine bus
    "frame_drop": Kind("message_or_node", {"probability": PROBABILITY},
                       meaning="the sender's frames are lost"),
    "frame_delay": Kind("message_or_node", {"delay_ms": Param(None, 0.0, 10000.0, unit="ms", meaning=(
        "how long each frame is held back, then sent in order"))}, meaning="the sender's frames arrive late"),
    "frame_duplicate": Kind("message_or_node", {"probability": PROBABILITY},
                            meaning="the sender's frames arrive twice (the same counter)"),
    "frame_corrupt": Kind("message_or_node", {"probability": PROBABILITY,
                                              "bits": Param(1.0, 1.0, 64.0, integer=True, unit="bits", meaning=(
                                                  "how many random bits are flipped (the checksum then fails)")),
                                              "dlc": Param(-1.0, -1.0, 8.0, integer=True, unit="bytes", meaning=(
                                                  "0 to 8: the frame cut or padded to this length instead; "
                                                  "-1: flip bits"))},
                          meaning="the sender's frames are garbled"),   # ≥ 0: a wrong length
    "babbling": Kind("message", {"frames_per_s": Param(2000.0, 1.0, 20000.0, unit="1/s", meaning=(
        "how many frames a second the babbler sends"))},
        meaning="a node outside the rig floods the bus with the target's identifier and garbage data"),
    "bus_off": Kind("node", meaning="the node's CAN controller leaves the machine bus (its application runs on) "
                                    "and returns when the fault ends"),
    # hydraulics and load
    "pump_loss": Kind("none", {"flow_scale": Param(0.0, 0.0, 1.0, unit="1", meaning=(
        "the fraction of the pump's flow left"))}, meaning="the pump delivers less (0: nothing)"),
    "hose_burst": Kind("joint", {"chamber": Param("A", choices=("A", "B"), unit="A or B", meaning=(
        "the cylinder chamber whose hose bursts: A the piston side, B the rod side")),
        "bore_mm": Param(6.0, 0.5, 30.0, unit="mm", meaning="the leak's equivalent orifice diameter")},
        meaning="a hose between valve and cylinder bursts: its side's pressure is lost at the valve, the holding "
                "valve keeps the cylinder's"),
    "load_drop": Kind("none", lasting=False, meaning="the payload falls off at at_s"),
    # the operator
    "operator_silent": Kind("none", meaning="the operator's unit sends nothing"),
    "deadman_release": Kind("none", meaning="the operator lets go of the dead-man switch"),
}


@dataclass(frozen=True)
class Fault:
    index: int
    kind: str
    target: str          # normalised: "Message.Signal", a message, a joint, a node, or ""
    at_s: float
    for_s: float | None  # None: to the end of the run
    params: dict[str, float | str]

    @property
    def end_s(self) -> float:
        return math.inf if self.for_s is None else self.at_s + self.for_s

    def active(self, now: float) -> bool:
        return self.at_s - EPS <= now < self.end_s - EPS

    def as_dict(self) -> dict:
        return {"index": self.index, "kind": self.kind, "target": self.target, "start_s": self.at_s,
                "end_s": None if self.for_s is None else self.end_s, "params": self.params}


DISTANCES = ("tool_excursion_max_m", "tool_excursion_min_m", "path_deviation_max_m")   # checks of a distance (m)
CHECKS = ("controller_mode", "valve_state", "dm1_spn", "motion_stops", *DISTANCES, "recovers")
FROM_START = "the fault's start (`after`), or the run's start"
#: check: (its value, what it is timed from, what it measures and when it passes)
CHECK_REFERENCE = {
    "controller_mode": ("a `ControllerMode` name", FROM_START,
                        "the latency (s) until the controller's status first shows the mode; at most `within_s`"),
    "valve_state": ("a `ValveMode` name, with `target` the joint or valve", FROM_START,
                    "the latency (s) until that valve's status first shows the mode; at most `within_s`"),
    "dm1_spn": ("an SPN (integer)", FROM_START,
                "the latency (s) until a DM1 first carries the SPN; at most `within_s` (never: the SPNs that were "
                "seen are listed)"),
    "motion_stops": ("true", FROM_START, "when (s) the true tool centre's speed, averaged over 0.5 s, stays below "
                                         "0.01 m/s to the fault's end (or the run's); at most `within_s`"),
    "tool_excursion_max_m": ("m", FROM_START, "the farthest (m) the true tool centre gets from where it was at the "
                                              "start, up to `within_s`; at most the value (a fault at rest)"),
    "tool_excursion_min_m": ("m, above 0", FROM_START, "the same distance (m); at least the value (proof the fault "
                                                       "moved the crane)"),
    "path_deviation_max_m": ("m", FROM_START, "the farthest (m) the true tool centre gets from the planned path, up "
                                              "to `within_s`; at most the value (a fault in motion)"),
    "recovers": ("true", "the fault's end (it needs `after` a fault with `for_s`)",
                 "how long (s) until the controller is heard with its fault flags clear and no valve in fail-safe "
                 "or fault, and so to the run's end; at most `within_s`"),
}


@dataclass(frozen=True)
class Expectation:
    index: int
    after: int | None          # the fault it is timed from; None: the run's start
    within_s: float | None     # None: to the end of the run
    check: str                 # one of CHECKS
    value: float | int | bool | str
    target: str = ""           # valve_state: the joint

    def describe(self) -> str:
        what = f"{self.check} = {self.value}" + (f" ({self.target})" if self.target else "")
        when = f"after fault {self.after}" if self.after is not None else "from the start"
        return f"{what} {when}" + (f" within {self.within_s:g} s" if self.within_s is not None else "")


def _entries(cfg: Config, key: str) -> list[Config]:
    if key not in cfg:
        return []
    items = cfg.get(key, list)
    if not all(isinstance(item, dict) for item in items):
        raise ConfigError(f"{cfg.source}: '{key}' must be an array of tables ([[{key}]])")
    return [Config(item, cfg.source, f"{key}[{i}]") for i, item in enumerate(items)]


def read_faults(cfg: Config, codecs: dict[str, Codec], crane: CraneSpec) -> tuple[Fault, ...]:
    return tuple(_fault(i, table, codecs, crane) for i, table in enumerate(_entries(cfg, "faults")))


def _fault(index: int, table: Config, codecs: dict[str, Codec], crane: CraneSpec) -> Fault:
    kind_name = table.get("kind", str)
    kind = KINDS.get(kind_name)
    if kind is None:
        raise ConfigError(f"{table.source}: [{table.path}] key 'kind': unknown fault {kind_name!r} "
                          f"(one of {', '.join(KINDS)})")
    table.check_known({"kind", "at_s", "for_s", *kind.params, *(() if kind.target == "none" else ("target",))})
    at_s = table.number("at_s", minimum=0.0)
    for_s = table.number("for_s", minimum=0.001) if "for_s" in table else None
    if for_s is not None and not kind.lasting:
        raise ConfigError(f"{table.source}: [{table.path}] key 'for_s': a {kind_name} happens at at_s, it has no "
                          "duration")
    target = _target(table, kind, kind_name, codecs, crane)
    params = _params(table, kind)
    if kind_name == "valve_reset":   # it lasts while the valve boots
        for_s = params["boot_s"]
    return Fault(index, kind_name, target, at_s, for_s, params)


def _params(table: Config, kind: Kind) -> dict[str, float | str]:
    out: dict[str, float | str] = {}
    for key, p in kind.params.items():
        if p.choices:
            value = table.get(key, str, p.default)
            if value not in p.choices:
                raise ConfigError(f"{table.source}: [{table.path}] key '{key}' must be one of "
                                  f"{', '.join(p.choices)}, got {value!r}")
            out[key] = value
            continue
        if p.default is None:
            value = table.number(key, minimum=p.minimum, maximum=p.maximum)
        else:
            value = table.number(key, p.default, minimum=p.minimum, maximum=p.maximum)
        keeps_nan = isinstance(p.default, float) and math.isnan(p.default)   # NaN: "not given"
        if not math.isfinite(value) and not (keeps_nan and math.isnan(value)):
            raise ConfigError(f"{table.source}: [{table.path}] key '{key}' must be a finite number, got {value}")
        if p.integer and value != int(value):
            raise ConfigError(f"{table.source}: [{table.path}] key '{key}' must be a whole number, got {value}")
        out[key] = value
    return out


def _target(table: Config, kind: Kind, name: str, codecs: dict[str, Codec], crane: CraneSpec) -> str:
    where = f"{table.source}: [{table.path}] key 'target'"
    if kind.target == "none":
        return ""
    raw = table.get("target", str)
    machine, rig = codecs["machine"], codecs["rig"]
    if kind.target in ("signal", "analog", "sensor_message"):
        return _signal_target(raw, kind.target, where, machine, rig)
    if kind.target in ("valve", "joint"):
        return _joint_target(raw, kind.target, where, crane)
    if kind.target == "node":
        if raw not in RIG_NODES:
            raise ConfigError(f"{where}: {name} needs a node on the machine bus, one of {', '.join(RIG_NODES)}; "
                              f"got {raw!r}")
        return raw
    if raw in machine.messages:
        return raw
    if kind.target == "message_or_node" and raw in BUS_NODES:
        return raw
    wanted = "a machine-bus message" + (" or node" if kind.target == "message_or_node" else "")
    raise ConfigError(f"{where}: {name} needs {wanted} of the DBC; got {raw!r}")


def _signal_target(raw: str, what: str, where: str, machine: Codec, rig: Codec) -> str:
    message, _, signal = raw.partition(".")
    codec = machine if message in machine.messages else rig if message in rig.messages else None
    if codec is None:
        raise ConfigError(f"{where}: no DBC message {message!r}")
    spec = codec.message(message)
    sender = spec.senders[0] if spec.senders else ""
    analog = codec is rig and message.startswith("ValveInputs_")
    if what == "sensor_message":
        if sender not in SENSOR_SENDERS or signal:
            raise ConfigError(f"{where}: {raw!r} is not a CAN sensor's message ({', '.join(SENSOR_SENDERS)} send them)")
        return message
    if what == "analog" and not (analog and signal in ("AnalogInput1", "AnalogInput2")):
        raise ConfigError(f"{where}: a wire break needs a valve's analog input, e.g. 'ValveInputs_2.AnalogInput2'; "
                          f"got {raw!r}")
    if sender not in SENSOR_SENDERS and not analog:
        raise ConfigError(f"{where}: {message} is not measured by a sensor (its sender is {sender or 'nobody'})")
    signal = signal or message
    if signal not in spec.by_name or signal == "SensorStatus":
        raise ConfigError(f"{where}: {message} has no measured signal {signal!r} "
                          f"(signals: {', '.join(s.name for s in spec.signals)})")
    return f"{message}.{signal}"


def _joint_target(raw: str, what: str, where: str, crane: CraneSpec) -> str:
    by_valve = {f"Valve{crane.joint(j).valve_number}": j for j in JOINTS}
    joint = by_valve.get(raw, raw)
    allowed = JOINTS if what == "valve" else tuple(j for j in JOINTS if j != "slew")
    if joint not in allowed:
        raise ConfigError(f"{where}: needs a joint ({', '.join(allowed)})" +
                          (f" or valve ({', '.join(by_valve)})" if what == "valve" else "") + f"; got {raw!r}")
    return joint


def read_expectations(cfg: Config, faults: tuple[Fault, ...], crane: CraneSpec) -> tuple[Expectation, ...]:
    out: list[Expectation] = []
    for i, table in enumerate(_entries(cfg, "expect")):
        table.check_known({"after", "within_s", *CHECKS, *(("target",) if "valve_state" in table else ())})
        after = int(table.number("after", minimum=0)) if "after" in table else None
        if after is not None and (after >= len(faults) or after != table.data["after"]):
            which = f"(0..{len(faults) - 1})" if faults else "(there are none)"
            raise ConfigError(f"{table.source}: [{table.path}] key 'after' must index [[faults]] {which}, got "
                              f"{table.data['after']!r}")
        within = table.number("within_s", minimum=0.0) if "within_s" in table else None
        checks = [c for c in CHECKS if c in table]
        if not checks:
            raise ConfigError(f"{table.source}: [{table.path}] names no check (one of {', '.join(CHECKS)})")
        if "recovers" in checks and (after is None or faults[after].for_s is None):
            raise ConfigError(f"{table.source}: [{table.path}] key 'recovers' needs 'after' a fault that ends "
                              "(with for_s)")
        for check in checks:
            value, target = _check_value(table, check, crane)
            out.append(Expectation(i, after, within, check, value, target))
    return tuple(out)


def _check_value(table: Config, check: str, crane: CraneSpec) -> tuple[float | int | bool | str, str]:
    where = f"{table.source}: [{table.path}] key '{check}'"
    if check == "controller_mode":
        value = table.get(check, str)
        if value not in ControllerMode.__members__:
            raise ConfigError(f"{where} must be one of {', '.join(ControllerMode.__members__)}, got {value!r}")
        return value, ""
    if check == "valve_state":
        value = table.get(check, str)
        if value not in ValveMode.__members__:
            raise ConfigError(f"{where} must be one of {', '.join(ValveMode.__members__)}, got {value!r}")
        if "target" not in table:
            raise ConfigError(f"{where} needs a 'target' (the joint or valve)")
        return value, _joint_target(table.get("target", str), "valve", f"{table.source}: [{table.path}] key 'target'",
                                    crane)
    if check == "dm1_spn":
        value = table.number(check, minimum=1, maximum=(1 << 19) - 1)
        if value != int(value):
            raise ConfigError(f"{where} must be an integer SPN, got {value}")
        return int(value), ""
    if check in DISTANCES:
        value = table.number(check, minimum=0.0)
        if check == "tool_excursion_min_m" and value <= 0:
            raise ConfigError(f"{where} must be above 0 m: a distance of at least 0 holds whatever happens")
        return value, ""
    value = table.get(check, bool)
    if not value:
        raise ConfigError(f"{where} can only be true (leave it out otherwise)")
    return True, ""
