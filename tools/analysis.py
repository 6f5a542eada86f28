"""What `cranehil analyze` computes from a recording: the series people look at, the run's own metrics and verdicts,
and what else the log shows.

Decodes the raw frames in columns (`FrameReader` batches through
`SignalColumns`; nothing else is loaded) into time series: the true tool
centre and the controller's reference, the joints as built (truth) and as
the controller's sensors reported them, cylinder pressures, spool positions,
the controller's mode, flow-sharing factor and deflection estimate next to
the plant's true deflection, the pump energy, and the bus load per second
from the raw frames. The metrics and the verdicts of the scenario's
`[bounds]` and `[[expect]]` are the run's own: the recording judged by the
code that judges a run (`judge_recording`, what `run --json` reports), not a
second set computed here; beside them, what only the analysis measures
(`EXTRAS`). The faults the run injected (`/faults`), its seed, crane, the
crane as built and the valve sets it loaded come from the file.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from cranehil.dbc.busload import frame_bits
from cranehil.dbc.vocabulary import JOINT_SENSORS, ControllerMode
from cranehil.rig.recording.frame_columns import FrameReader
from cranehil.rig.recording.log_reader import LogError
from cranehil.rig.recording.run_file import STORE_PREFIX
from cranehil.rig.recording.signal_columns import SignalColumns

from .judge import Judgement, judge_recording
from .recorded_run import recorded_scenario

SERIES = {"/rig/PlantTool": ("ToolX", "ToolY"), "/machine/ControllerReference": ("ToolRefX", "ToolRefY",
                                                                                 "ToolVelRefX", "ToolVelRefY"),
          "/rig/PlantJoints": ("ShoulderAngle", "ElbowAngle", "ExtensionLength"),
          "/machine/ControllerStatus": ("FlowSharingFactor", "DeflectionEstimate", "Mode"),
          "/rig/PlantDeflection": ("ElbowDeflection",), "/rig/PlantEnergy": ("LoadSensingEnergy",),
          **{f"/machine/CylinderPressures_{j}": ("PistonPressure", "RodPressure")
             for j in ("Shoulder", "Elbow", "Extension")},
          **{f"/rig/ValveInputs_{n}": ("SpoolPosition",) for n in range(4)},
          **{f"/machine/{message}": (message,) for message in JOINT_SENSORS.values()}}
#: what only the analysis measures: (unit, meaning)
EXTRAS = {"flow_sharing_min": ("1", "the lowest flow-sharing factor the controller applied (1: never flow limited)"),
          "deflection_estimate_rms_error_rad": ("rad", "RMS error of the controller's deflection estimate against "
                                                       "the plant's true deflection"),
          **{f"{j}_pressure_max_bar": ("bar", f"highest {j} cylinder pressure, either chamber")
             for j in ("shoulder", "elbow", "extension")},
          **{f"{bus}_bus_load_max_pct": ("%", f"highest {bus} bus load over a second, of its bit rate")
             for bus in ("machine", "rig")}}


@dataclass
class Analysis:
    series: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)   # topic → "t" and signals
    bus_load: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)   # bus → (s, fraction)
    metrics: dict[str, float] = field(default_factory=dict)   # the run's own (`judge_recording`), then EXTRAS
    scenario: str | None = None
    judgement: Judgement | None = None   # the scenario's bounds and expectations, judged on the recording
    bounds: dict[str, float] = field(default_factory=dict)
    faults: list[dict] = field(default_factory=list)   # as on /faults: kind, target, start_s, end_s, params
    run: dict[str, str] = field(default_factory=dict)  # the run's metadata (seed, as_built, ...)
    valve_sets: list[str] = field(default_factory=list)   # the valve store files the run loaded
    crane: str = ""   # the crane file the run attached
    valve_of: dict[int, str] = field(default_factory=lambda: dict(enumerate(("slew", "shoulder", "elbow",
                                                                              "extension"))))

    def mode_changes(self) -> list[tuple[float, str]]:
        """(t s, mode name) where the controller's mode changed, the first one included."""
        status = self.series.get("/machine/ControllerStatus")
        if status is None or not len(status["t"]):
            return []
        mode = status["Mode"]
        at = [0, *np.flatnonzero(mode[1:] != mode[:-1]) + 1]
        return [(float(status["t"][i]), _mode_name(mode[i])) for i in at]


def _mode_name(value: float) -> str:
    try:
        return ControllerMode(int(value)).name
    except ValueError:
        return str(int(value))


def analyze(path: str | Path, progress: Callable[[int], None] | None = None) -> Analysis:
    path = Path(path)
    reader = FrameReader(path)   # checks the file
    decoders = {bus: SignalColumns(reader.log.codecs[bus]) for bus in reader.buses if bus in reader.log.codecs}
    out = Analysis()
    parts: dict[str, list[np.ndarray]] = defaultdict(list)
    bits: dict[str, np.ndarray] = {}
    t0_ns = reader.log.start_ns
    for batch in reader.batches():
        second = (batch.log_time_ns - t0_ns) // 1_000_000_000
        wire = np.where(batch.extended, frame_bits(batch.dlc.astype(np.int64), True),
                        frame_bits(batch.dlc.astype(np.int64), False))
        for i, bus in enumerate(reader.buses):
            on_bus = batch.bus == i
            per_s = np.bincount(second[on_bus], weights=wire[on_bus])
            total = bits.get(bus, np.zeros(0))
            if len(per_s) > len(total):
                total = np.pad(total, (0, len(per_s) - len(total)))
            total[:len(per_s)] += per_s
            bits[bus] = total
            if bus not in decoders:
                continue
            for message in decoders[bus].decode(batch, i):
                topic = f"/{bus}/{message.name}"
                if topic in SERIES:
                    parts[topic].append(np.column_stack([message.t, *(message.signals[s] for s in SERIES[topic])]))
        if progress:
            progress(len(batch))
    for topic, chunks in parts.items():
        arr = np.concatenate(chunks)
        arr = arr[np.argsort(arr[:, 0], kind="stable")]
        _, last = np.unique(arr[::-1, 0], return_index=True)   # one sample per time stamp, the last one
        arr = arr[len(arr) - 1 - last]
        out.series[topic] = {"t": arr[:, 0], **{s: arr[:, i + 1] for i, s in enumerate(SERIES[topic])}}
    codecs = reader.log.codecs   # a bus the DBCs do not name (a can_logger file's) counts at the machine bus's rate
    for bus, per_s in bits.items():
        seconds = np.flatnonzero(per_s)
        out.bus_load[bus] = (seconds, per_s[seconds] / codecs.get(bus, codecs["machine"]).bitrate)
    if "/rig/PlantTool" not in out.series:
        raise LogError(f"{path}: no /rig/PlantTool channel: not a rig recording with the plant's truth")
    _from_file(out, path)
    scenario = recorded_scenario(path)
    if scenario is not None:
        out.scenario, out.bounds = scenario.name, dict(scenario.bounds)
        out.valve_of = {scenario.crane.joint(j).valve_number: j for j in JOINT_SENSORS}
        out.judgement = judge_recording(path, scenario)
        out.metrics.update({k: v for k, v in out.judgement.metrics.items()   # the scalars (not a list per step)
                            if isinstance(v, int | float) and not isinstance(v, bool)})
    _extras(out)
    return out


def _from_file(out: Analysis, path: Path) -> None:
    """The run's metadata, its faults and the valve sets it loaded."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        out.run = next((r.metadata for r in reader.iter_metadata() if r.name == "run"), {})
        out.faults = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/faults"])]
        attached = [a.name for a in reader.iter_attachments()]
    out.valve_sets = [name[len(STORE_PREFIX):] for name in attached
                      if name.startswith(STORE_PREFIX) and not name.endswith(".calibration.json")]
    out.crane = next((name for name in attached if name.endswith(".toml") and not name.startswith("scenario-")
                      and "/" not in name), "")


def _extras(out: Analysis) -> None:
    """What only the analysis measures (`EXTRAS`), in their units."""
    m = out.metrics
    status = out.series.get("/machine/ControllerStatus")
    if status is not None:
        m["flow_sharing_min"] = float(np.nanmin(status["FlowSharingFactor"]))
        truth = out.series.get("/rig/PlantDeflection")
        if truth is not None and np.any(status["DeflectionEstimate"] != 0):
            est = np.interp(truth["t"], status["t"], status["DeflectionEstimate"])
            m["deflection_estimate_rms_error_rad"] = float(np.sqrt(np.mean((est - truth["ElbowDeflection"]) ** 2)))
    for j in ("Shoulder", "Elbow", "Extension"):
        p = out.series.get(f"/machine/CylinderPressures_{j}")
        if p is not None:
            m[f"{j.lower()}_pressure_max_bar"] = float(np.nanmax([p["PistonPressure"], p["RodPressure"]])) / 1e5
    for bus, (_, load) in out.bus_load.items():
        m[f"{bus}_bus_load_max_pct"] = 100.0 * float(load.max())
