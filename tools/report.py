"""Plots of an analysed recording, as PNG files and one self-contained HTML report (the PNGs inlined).

The report says what the run was (scenario, seed, crane, the crane as built against its data sheet, the valve
sets it loaded, the faults it injected), how it did (the run's metrics with units, each bound and expectation
with its verdict in colour) and shows it: the tool-centre path against the reference, the velocity, each joint
as built beside what its sensor told the controller (one unit per plot: angles in rad, the extension in m),
cylinder pressures in bar, spool positions by joint, the flow-sharing factor and the bus load. On every plot over
time the faults are shaded spans and the controller's mode changes vertical lines. With a second analysis
(`compare`) every plot overlays it, dashed, and the metrics table has its column. matplotlib with the Agg
backend: no display needed.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from cranehil.dbc.vocabulary import JOINT_SENSORS
from cranehil.rig.operator.path_metrics import METRICS

from .analysis import EXTRAS, Analysis

BAR = 1e5
STYLE = """body{font-family:sans-serif;max-width:64rem;margin:1rem auto;padding:0 1rem;color:#222}
table{border-collapse:collapse;margin:.5rem 0;width:100%;table-layout:auto}td,th{border:1px solid #ccc;
padding:.2rem .4rem;text-align:left;vertical-align:top}td.n{text-align:right;font-variant-numeric:tabular-nums;
white-space:nowrap}.pass{background:#d7f5d7}.FAIL{background:#f9d0d0}.nj{background:#eee}img{max-width:100%}
caption{text-align:left;font-weight:bold}"""
Draw = Callable[[plt.Axes, Analysis, str, str], None]   # draw(ax, analysis, line style, label suffix)


def _figure(name: str, out_dir: Path, runs: list[tuple[Analysis, str, str]], draw: Draw, timed: bool = True) -> Path:
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for a, style, suffix in runs:
        draw(ax, a, style, suffix)
    if timed:
        _events(ax, runs[0][0])
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path = out_dir / f"{name}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _events(ax: plt.Axes, a: Analysis) -> None:
    """The faults as shaded spans (to the run's end when they last), the controller's mode changes as lines."""
    end = float(a.series["/rig/PlantTool"]["t"][-1])
    for f in a.faults:
        stop = f["end_s"] if f["end_s"] is not None else end
        ax.axvspan(f["start_s"], max(stop, f["start_s"] + 0.05), color="tab:red", alpha=0.15,
                   label=f"fault {f['index']}: {f['kind']}")
    for t, mode in a.mode_changes():
        ax.axvline(t, color="0.4", lw=0.8, ls=":")
        ax.annotate(mode, (t, 1.0), xycoords=("data", "axes fraction"), fontsize=6, rotation=90, va="top",
                    ha="right", color="0.3")


def _path(ax, a, style, suffix):
    tool, ref = a.series["/rig/PlantTool"], a.series.get("/machine/ControllerReference")
    ax.plot(tool["ToolX"], tool["ToolY"], style, label=f"tool centre (true){suffix}")
    if ref is not None:   # the controller sends (0, 0) until its reference starts where the tool is
        started = (ref["ToolRefX"] != 0.0) | (ref["ToolRefY"] != 0.0)
        ax.plot(ref["ToolRefX"][started], ref["ToolRefY"][started], style, alpha=0.5, label=f"reference{suffix}")
    ax.set(xlabel="radius x (m)", ylabel="height y (m)", title="tool-centre path")
    ax.set_aspect("equal", adjustable="datalim")


def _velocity(ax, a, style, suffix):
    ref = a.series.get("/machine/ControllerReference")
    if ref is not None:
        for k, what in (("ToolVelRefX", "x"), ("ToolVelRefY", "y")):
            ax.plot(ref["t"], ref[k], style, label=f"reference velocity {what}{suffix}")
    ax.set(xlabel="t (s)", ylabel="m/s", title="tool-centre reference velocity")


def _joints(names: tuple[str, ...], unit: str) -> Draw:
    truth = {"shoulder": "ShoulderAngle", "elbow": "ElbowAngle", "extension": "ExtensionLength"}

    def draw(ax, a, style, suffix):
        joints = a.series.get("/rig/PlantJoints", {})
        for j in names:
            if truth[j] in joints:
                line, = ax.plot(joints["t"], joints[truth[j]], style, label=f"{j} (true){suffix}")
                sensor = a.series.get(f"/machine/{JOINT_SENSORS[j]}")
                if sensor is not None:
                    ax.plot(sensor["t"], sensor[JOINT_SENSORS[j]], ".", ms=1.5, color=line.get_color(),
                            label=f"{j} as its sensor said{suffix}")
        ax.set(xlabel="t (s)", ylabel=unit, title="joint" + ("s" if len(names) > 1 else "") + ", true and sensed")
    return draw


def _pressures(ax, a, style, suffix):
    for j in ("Shoulder", "Elbow", "Extension"):
        p = a.series.get(f"/machine/CylinderPressures_{j}")
        if p is not None:
            line, = ax.plot(p["t"], p["PistonPressure"] / BAR, style, label=f"{j.lower()} piston{suffix}")
            ax.plot(p["t"], p["RodPressure"] / BAR, ":", color=line.get_color(), label=f"{j.lower()} rod{suffix}")
    ax.set(xlabel="t (s)", ylabel="bar", title="cylinder pressures")


def _spools(ax, a, style, suffix):
    for n, joint in sorted(a.valve_of.items()):
        v = a.series.get(f"/rig/ValveInputs_{n}")
        if v is not None:
            ax.plot(v["t"], v["SpoolPosition"], style, label=f"{joint} valve{suffix}")
    ax.set(xlabel="t (s)", ylabel="fraction of stroke", title="spool positions")


def _sharing(ax, a, style, suffix):
    status = a.series.get("/machine/ControllerStatus")
    if status is not None:
        ax.plot(status["t"], status["FlowSharingFactor"], style, label=f"flow-sharing factor{suffix}")
    ax.set(xlabel="t (s)", ylabel="factor (1: not flow limited)", title="flow sharing", ylim=(-0.05, 1.05))


def _busload(ax, a, style, suffix):
    for bus, (t, load) in a.bus_load.items():
        ax.step(t, 100 * load, style, where="post", label=f"{bus}{suffix}")
    ax.set(xlabel="t (s)", ylabel="% of bit rate", title="bus load per second")


PLOTS: list[tuple[str, Draw, bool]] = [
    ("path", _path, False), ("velocity", _velocity, True), ("angles", _joints(("shoulder", "elbow"), "rad"), True),
    ("extension", _joints(("extension",), "m"), True), ("pressures", _pressures, True),
    ("spools", _spools, True), ("sharing", _sharing, True), ("busload", _busload, True)]


def write_report(a: Analysis, out_dir: Path, title: str, compare: Analysis | None = None,
                 names: tuple[str, str] = ("this run", "compared")) -> list[Path]:
    """The PNGs and `report.html` in `out_dir`; with `compare`, that run overlaid (dashed) and beside it."""
    out_dir.mkdir(parents=True, exist_ok=True)
    runs = [(a, "-", "")] + ([(compare, "--", f" ({names[1]})")] if compare is not None else [])
    pngs = [_figure(name, out_dir, runs, draw, timed) for name, draw, timed in PLOTS]
    images = "".join(f'<h3>{p.stem}</h3><img alt="{p.stem}" src="data:image/png;base64,'
                     f'{base64.b64encode(p.read_bytes()).decode()}">' for p in pngs)
    body = "".join([_run_table(a), _as_built_table(a), _faults_table(a), _metrics_table(a, compare, names),
                    _expectations_table(a, compare, names)])
    report = out_dir / "report.html"
    report.write_text(f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
                      f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1>{body}"
                      f"<h2>plots</h2>{images}</body></html>")
    return [*pngs, report]


def _table(caption: str, head: list[str], rows: list[list[str]]) -> str:
    cells = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    return f"<table><caption>{html.escape(caption)}</caption><tr>{cells}</tr>{''.join(rows)}</table>"


def _row(*cells: str, cls: dict[int, str] | None = None) -> str:
    cls = cls or {}
    return "<tr>" + "".join(f"<td class='{cls.get(i, '')}'>{c}</td>" for i, c in enumerate(cells)) + "</tr>"


def _run_table(a: Analysis) -> str:
    run = a.run
    rows = [_row("scenario", html.escape(a.scenario or "none recorded")),
            _row("seed", html.escape(run.get("seed", ""))), _row("crane", html.escape(a.crane or "not attached"))]
    rows += [_row("valve sets loaded", html.escape(", ".join(a.valve_sets) or "none: the data sheet's"))]
    rows += [_row(k, html.escape(run[k])) for k in ("cranehil", "git_revision", "overrides") if k in run]
    return _table("the run", ["what", "value"], rows)


def _as_built_table(a: Analysis) -> str:
    if "as_built" not in a.run:
        return ""
    built = json.loads(a.run["as_built"])
    rows = [_row(f"{j} valve", f"flow {_pct(d['flow_scale'])}, dead-band {_pct(d['deadband_scale'])}")
            for j, d in built["valves"].items()]
    rows += [_row(f"{j} sensor", f"offset {d['offset']:+.4g} {'m' if j == 'extension' else 'rad'}, gain "
                                 f"{_pct(d['gain'])}") for j, d in built["sensors"].items()]
    rows += [_row("pump", f"flow {_pct(built['pump_flow_scale'])}")]
    rows += [_row(k.removesuffix("_scale").replace("_", " "), _pct(v)) for k, v in built["structure"].items()]
    return _table(f"the crane as built against its data sheet (tolerance {built['tolerance']:g})",
                  ["part", "deviation"], rows)


def _pct(scale: float) -> str:
    return f"{100 * (scale - 1):+.1f} %"


def _faults_table(a: Analysis) -> str:
    if not a.faults:
        return ""
    rows = [_row(str(f["index"]), html.escape(f["kind"]), html.escape(f["target"] or "-"), f"{f['start_s']:g} s",
                 "the run's end" if f["end_s"] is None else f"{f['end_s']:g} s",
                 html.escape(", ".join(f"{k}={v}" for k, v in f["params"].items()))) for f in a.faults]
    return _table("faults injected", ["#", "kind", "target", "from", "to", "keys"], rows)


def _value(value: float | None, unit: str) -> str:
    if value is None or math.isnan(value):
        return "n/a"
    if math.isinf(value):
        return "inf"
    return f"{value:.4g} {unit if unit != '1' else ''}".rstrip()


def _metrics_table(a: Analysis, compare: Analysis | None, names: tuple[str, str]) -> str:
    known = {**{k: (u, m) for k, (u, m, _) in METRICS.items()}, **EXTRAS}
    head = ["metric", names[0], *([names[1]] if compare else []), "bound", "meaning"]
    rows = []
    keys = list(dict.fromkeys([*a.metrics, *(compare.metrics if compare is not None else {})]))
    for key in keys:   # both runs' metrics: the compared one may have a scenario this one has not
        value = a.metrics.get(key)
        unit, meaning = known.get(key, ("", ""))
        bound = a.bounds.get(key)
        verdict = a.judgement.bounds.get(key) if a.judgement is not None and bound is not None else None
        cells = [html.escape(key), _value(value, unit)]
        cls = {1: "" if verdict is None else "pass" if verdict else "FAIL"}
        if compare is not None:
            other = compare.judgement.bounds.get(key) if compare.judgement is not None and bound is not None else None
            cells.append(_value(compare.metrics.get(key), unit))
            cls[2] = "" if other is None else "pass" if other else "FAIL"
        cells += ["" if bound is None else _value(bound, unit), html.escape(meaning)]
        rows.append(_row(*cells, cls={**cls, **{i: f"n {cls.get(i, '')}" for i in range(1, len(cells) - 1)}}))
    return _table("metrics (the run's own; a coloured value has a bound: green passes, red fails)", head, rows)


def _expectations_table(a: Analysis, compare: Analysis | None, names: tuple[str, str]) -> str:
    if a.judgement is None or not a.judgement.verdicts:
        return ""
    others = compare.judgement.verdicts if compare is not None and compare.judgement is not None else []
    rows = []
    for i, v in enumerate(a.judgement.verdicts):
        cells = [html.escape(v.expectation), _value(v.measured, v.unit)]
        cls = {1: _word(v)}
        if compare is not None:   # a compared run without this expectation: an empty cell
            cells.append(_value(others[i].measured, others[i].unit) if i < len(others) else "")
            cls[2] = _word(others[i]) if i < len(others) else ""
        rows.append(_row(*cells, html.escape(v.note), cls={k: f"n {c}" for k, c in cls.items()}))
    head = ["expectation", names[0], *([names[1]] if compare else []), "note"]
    return _table("expectations ([[expect]], timed from their fault's start; recovers from its end)", head, rows)


def _word(v) -> str:
    return "nj" if not v.judged else "pass" if v.passed else "FAIL"
