"""What `cranehil analyze` computes from a recording: the series people look at, and the scenario's metrics.

Decodes the raw frames in columns (`FrameReader` batches through
`SignalColumns`; nothing else is loaded) into time series: the true tool
centre and the controller's reference, joint angles, cylinder pressures, spool
positions, the controller's flow-sharing factor and deflection estimate next
to the plant's true deflection, the pump energy, and the
bus load per second from the raw frames. Metrics:

- path error against the scenario's path when the recording carries the
  scenario (anchored at the first true tool centre, as the operator node
  does), else against the controller's reference;
- direction error at starts: the largest angle between the tool centre's
  velocity and the reference velocity in the first second of each start;
- the flow-sharing factor's minimum, the deflection estimate's RMS error,
  peak pressures, and the load-sensing pump energy.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cranehil.dbc.busload import frame_bits
from cranehil.rig.operator.path_metrics import PathError
from cranehil.rig.recording.frame_columns import FrameReader
from cranehil.rig.recording.log_reader import LogError
from cranehil.rig.recording.signal_columns import SignalColumns
from cranehil.rig.scenario import Scenario

from .recorded_run import recorded_scenario

SERIES = {"/rig/PlantTool": ("ToolX", "ToolY"), "/machine/ControllerReference": ("ToolRefX", "ToolRefY",
                                                                                 "ToolVelRefX", "ToolVelRefY"),
          "/rig/PlantJoints": ("ShoulderAngle", "ElbowAngle", "ExtensionLength"),
          "/machine/ControllerStatus": ("FlowSharingFactor", "DeflectionEstimate", "Mode"),
          "/rig/PlantDeflection": ("ElbowDeflection",), "/rig/PlantEnergy": ("LoadSensingEnergy",),
          **{f"/machine/CylinderPressures_{j}": ("PistonPressure", "RodPressure")
             for j in ("Shoulder", "Elbow", "Extension")},
          **{f"/rig/ValveInputs_{n}": ("SpoolPosition",) for n in range(4)}}


@dataclass
class Analysis:
    series: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)   # topic → "t" and signals
    bus_load: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)   # bus → (s, fraction)
    metrics: dict[str, float] = field(default_factory=dict)
    scenario: str | None = None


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
    _metrics(out, recorded_scenario(path))
    return out


def _metrics(out: Analysis, sc: Scenario | None) -> None:
    tool = out.series["/rig/PlantTool"]
    ref = out.series.get("/machine/ControllerReference")
    m = out.metrics
    if sc is not None:
        out.scenario = sc.name
        x0, y0 = tool["ToolX"][0], tool["ToolY"][0]
        sx, sy = sc.start_xy
        err = PathError(points=[(x - sx + x0, y - sy + y0) for x, y in sc.waypoints])
        moving = tool["t"] >= sc.lead_in_s
        for x, y in zip(tool["ToolX"][moving], tool["ToolY"][moving], strict=True):
            err.add_point(x, y)
        m["path_error_rms_m"], m["path_error_max_m"] = err.rms_m, err.max_m
        m["load_kg"] = sc.load_kg
    elif ref is not None:
        rx = np.interp(tool["t"], ref["t"], ref["ToolRefX"])
        ry = np.interp(tool["t"], ref["t"], ref["ToolRefY"])
        e = np.hypot(tool["ToolX"] - rx, tool["ToolY"] - ry)
        m["path_error_rms_m"], m["path_error_max_m"] = float(np.sqrt(np.mean(e ** 2))), float(e.max())
    if ref is not None and len(tool["t"]) > 2:
        vx, vy = np.gradient(tool["ToolX"], tool["t"]), np.gradient(tool["ToolY"], tool["t"])
        rvx, rvy = (np.interp(tool["t"], ref["t"], ref[k]) for k in ("ToolVelRefX", "ToolVelRefY"))
        speed = np.hypot(rvx, rvy)
        starts = np.flatnonzero((speed[1:] > 0.02) & (speed[:-1] <= 0.02)) + 1
        worst = 0.0
        for i in starts:
            window = (tool["t"] >= tool["t"][i]) & (tool["t"] < tool["t"][i] + 1.0) & \
                (np.hypot(vx, vy) > 0.2 * np.maximum(speed, 0.02))
            dot = vx[window] * rvx[window] + vy[window] * rvy[window]
            cross = vx[window] * rvy[window] - vy[window] * rvx[window]
            if window.any():
                worst = max(worst, float(np.degrees(np.abs(np.arctan2(cross, dot))).max()))
        m["direction_error_at_starts_deg"] = worst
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
            m[f"{j.lower()}_pressure_max_pa"] = float(np.nanmax([p["PistonPressure"], p["RodPressure"]]))
    energy = out.series.get("/rig/PlantEnergy")
    if energy is not None:
        m["pump_energy_j"] = float(energy["LoadSensingEnergy"][-1] - energy["LoadSensingEnergy"][0])
    for bus, (_, load) in out.bus_load.items():
        m[f"{bus}_bus_load_max"] = float(load.max())
