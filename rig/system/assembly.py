"""Wiring a scenario's nodes onto the buses and running them in one process.

Opens the machine and rig buses (the embedded `virtual` bus by default), builds
the plant, one valve per joint, the controller, the scenario's operator and the
recorder, runs them in lockstep (or real time), and returns the metrics with
the pass flags of the scenario's bounds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from cranehil.config import ConfigError
from cranehil.dbc.codec import Codec, bus_codecs
from cranehil.firmware_sim.valve_node import VALVE_BASE_ADDRESS, ValveNode, ValveSettings
from cranehil.gateway.controller_node import ControllerNode
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.model.kinematics import inverse_fixed_shoulder, inverse_two_link
from cranehil.rig.faults.install import faults_on, install_faults
from cranehil.rig.faults.observer import ObserverNode
from cranehil.rig.faults.verdicts import bound_verdicts, judge
from cranehil.rig.operator.operator_node import OperatorNode
from cranehil.rig.plant.as_built import AsBuilt
from cranehil.rig.plant.plant_node import PlantNode
from cranehil.rig.recording.recorder import RecorderNode
from cranehil.rig.recording.run_file import (
    attachments,
    default_out,
    partial_path,
    refuse_over_partial,
    run_metadata,
    settle_recording,
)
from cranehil.rig.scenario import Scenario
from cranehil.rig.valve_store import stored_sets, valve_store_path
from cranehil.runtime.clock import TICK_S
from cranehil.runtime.node import Node
from cranehil.runtime.node_class import node_class
from cranehil.runtime.runner import LocalRunner, RunStats

from .buses import bus_ports


@dataclass
class RunOptions:
    machine_bus: str | None = "virtual"
    rig_bus: str | None = "virtual"
    out: Path | None = None
    realtime: bool = False
    record: bool = True          # False: no recorder and no file (a run inside a sweep that keeps no MCAP)
    writer_process: bool = True  # False: the recorder writes in the run's own process (a sweep's worker)
    inject_faults: bool = True   # False: the scenario's [[faults]] do not happen, its [[expect]] are still judged
    join: tuple[str, ...] = ()   # rig nodes left to another process or device that takes part in lockstep
    join_timeout_s: float = 10.0   # how long the rig waits for a joined node's acknowledgement of a tick


def emulated_crane(crane: CraneSpec, codecs: dict[str, Codec], initial: dict[str, float], seed: int,
                   load_kg: float = 0.0, valve_program: int | None = None, built: AsBuilt | None = None,
                   valve_store: Path | None = None, plant_crane: CraneSpec | None = None) -> list[Node]:
    """The hardware a rig emulates: the plant as built (with its sensors; or `plant_crane` exactly, a fitted
    crane file, in place of the data sheet and its deviations) and one valve per joint, which knows the nominal
    data sheet or the set committed into `valve_store`."""
    plant = (PlantNode(crane, codecs, initial, seed, load_kg, built) if plant_crane is None
             else PlantNode(plant_crane, codecs, initial, seed, load_kg))
    valves = []
    for j in JOINTS:
        number = crane.joint(j).valve_number
        store = valve_store_path(valve_store, j) if valve_store else None
        valves.append(ValveNode(crane.joint(j), ValveSettings(number, VALVE_BASE_ADDRESS + number, store,
                                                              program=valve_program), codecs))
    return [plant, *valves]


def initial_pose(scenario: Scenario) -> dict[str, float]:
    """The joints (rad, m) where the scenario's start puts them; a start outside a joint's range is refused."""
    crane = scenario.crane
    if crane.joint("extension").locked:  # no telescope: both angles from the start point
        l2 = crane.joint("extension").minimum
        alpha, beta = inverse_two_link(crane.l1_m, l2, *scenario.start_xy)
    else:
        alpha = scenario.shoulder_rad
        beta, l2 = inverse_fixed_shoulder(crane.l1_m, alpha, *scenario.start_xy)
    initial = {"slew": 0.0, "shoulder": alpha, "elbow": beta, "extension": l2}
    for j in JOINTS:
        spec = crane.joint(j)
        if not spec.minimum <= initial[j] <= spec.maximum:
            raise ValueError(f"scenario {scenario.name}: start puts the {j} at {initial[j]:.3f}, outside its range")
    return initial


def build_nodes(scenario: Scenario, codecs: dict[str, Codec], out: Path, realtime: bool = False,
                record: bool = True, controller_options: dict[str, float] | None = None,
                writer_process: bool = True, leave_out: tuple[str, ...] = (),
                metadata: dict[str, str] | None = None, plant_crane: CraneSpec | None = None,
                ) -> tuple[list[Node], OperatorNode, RecorderNode | None]:
    """The scenario's nodes; without `record` no recorder (and no file): a process that hosts another node.
    `controller_options` are the controller's keyword arguments (gains), for re-simulation; without
    `writer_process` the recorder writes in this process. The controller is cranehil's or the scenario's
    `controller_node` class; the nodes named in `leave_out` are not built (another process or device is
    them). The recorder writes `partial_path(out)`: `settle_recording` puts it in place once the run has
    finished; `metadata` adds to the run's (a re-simulation names the recording it came from); `plant_crane`
    builds the plant from that crane file exactly (`emulated_crane`)."""
    crane = scenario.crane
    initial = initial_pose(scenario)
    if scenario.valve_store is not None:   # a set made on another crane file or for another valve is refused
        stored_sets(scenario.valve_store, {j: crane.joint(j).valve_number for j in JOINTS}, crane, scenario.name,
                    scenario.seed, scenario.plant.as_dict())
    plant, *valves = emulated_crane(crane, codecs, initial, scenario.seed, scenario.load_kg, scenario.valve_program,
                                    scenario.plant, scenario.valve_store, plant_crane)
    controller = _controller(scenario, codecs, controller_options)
    operator = OperatorNode(scenario, codecs)
    nodes: list[Node] = [n for n in (plant, *valves, controller, operator) if n.name not in leave_out]
    refuse_faults_on_joined(scenario, leave_out, codecs)
    nodes += install_faults(nodes, scenario.faults, crane, codecs, scenario.seed)
    if scenario.faults or scenario.expectations:
        nodes.append(ObserverNode(crane, codecs))
    if not record:
        return nodes, operator, None
    out.parent.mkdir(parents=True, exist_ok=True)
    refuse_over_partial(out)
    recorder = RecorderNode(codecs, partial_path(out), attachments=attachments(scenario),
                            metadata={**run_metadata(scenario), **(metadata or {})}, sim_time=not realtime,
                            background=writer_process,
                            faults=[f.as_dict() for f in scenario.faults])
    return [*nodes, recorder], operator, recorder


def refuse_faults_on_joined(scenario: Scenario, joined: tuple[str, ...], codecs: dict[str, Codec]) -> None:
    """Refuse a fault that would act in a node another program is: the rig cannot make it happen there."""
    outside = faults_on(scenario.faults, joined, scenario.crane, codecs)
    if outside:
        raise ConfigError(f"{scenario.source}: [faults[{outside[0].index}]] ({outside[0].kind}) acts in a node "
                          f"joined from outside the rig ({', '.join(joined)}), where the rig cannot make it happen")


def _controller(scenario: Scenario, codecs: dict[str, Codec], options: dict[str, float] | None) -> Node:
    """cranehil's controller, or the scenario's `controller_node` class in its place (made the same way)."""
    make = node_class(scenario.controller_node) if scenario.controller_node else ControllerNode
    node = make(scenario.crane, codecs, **{**scenario.controller, **(options or {})})
    if node.name != "Controller":
        raise ConfigError(f"{scenario.source}: key 'controller_node': {scenario.controller_node} names its node "
                          f"{node.name!r}; the controller's place needs the name 'Controller'")
    return node


def run_nodes(nodes: list[Node], duration_s: float, options: RunOptions,
              until: Callable[[], bool] | None = None) -> RunStats:
    """Run nodes that all live in this process on the option's buses, tick by tick (or in real time); close them."""
    try:
        with bus_ports(options.machine_bus, options.rig_bus) as ports:
            if options.join:   # the rig's clock ticks the nodes here and waits for the joined ones too
                runner = LocalRunner(nodes, ports, TICK_S, clock_node=Node("RigClock", bus_codecs()),
                                     remote_participants=options.join, ack_timeout_s=options.join_timeout_s,
                                     joined=options.join)
                return runner.run_lockstep(duration_s, until)
            runner = LocalRunner(nodes, ports, TICK_S)
            if options.realtime:
                return runner.run_realtime(duration_s, until)
            return runner.run_in_process(duration_s, until)
    finally:
        for node in nodes:
            node.close()


def run_scenario(scenario: Scenario, options: RunOptions) -> dict:
    """Run `scenario` to its end; its metrics, the pass flag of every bound and expectation, and the verdicts.
    Without `options.inject_faults` the run is the same crane and script with nothing going wrong, judged
    against the same expectations, timed from where the faults would have started (the vacuity check)."""
    codecs = bus_codecs()
    out = options.out or default_out(scenario)
    staged = scenario if options.inject_faults else replace(scenario, faults=())
    nodes, operator, recorder = build_nodes(staged, codecs, out, options.realtime, options.record,
                                            writer_process=options.writer_process, leave_out=options.join)
    try:
        stats = run_nodes(nodes, scenario.duration_s, options,
                          lambda: operator.done or (recorder is not None and recorder.error is not None))
    except BaseException:
        if recorder is not None:
            settle_recording(out, recorder, finished=False)
        raise
    if recorder is not None:
        settle_recording(out, recorder, finished=True)
        if recorder.error is not None:
            raise recorder.error
    metrics = operator.metrics()
    passed = bound_verdicts(scenario.bounds, metrics)
    observer = next((n for n in nodes if isinstance(n, ObserverNode)), None)
    verdicts = (judge(scenario.expectations, scenario.faults, observer.seen, scenario.waypoints)
                if observer is not None else [])
    passed.update({f"expect[{v.index}] {v.check}": v.passed for v in verdicts})
    return {
        "scenario": scenario.name, "seed": scenario.seed, "sim_time_s": stats.sim_time_s,
        "wall_time_s": stats.wall_time_s, **metrics, "passed": passed, "ticks": stats.ticks,
        **({"expectations": [v.as_dict() for v in verdicts]} if verdicts else {}),
        **({"frames": dict(recorder.frames), "mcap": str(out)} if recorder is not None else {}),
        **({"missed_cycles": stats.missed_cycles, "max_lateness_s": stats.max_lateness_s,
            "p99_lateness_s": stats.p99_lateness_s, **stats.late_cycles} if options.realtime else {}),
    }
