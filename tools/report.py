"""Plots of an analysed recording, as PNG files and one self-contained HTML report (the PNGs inlined).

Tool-centre path against the reference, velocities, joint angles, cylinder
pressures (bar at this edge), spool positions and the bus load over time; the
metrics as a table. matplotlib with the Agg backend: no display needed.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from .analysis import Analysis

BAR = 1e5


def _figure(name: str, out_dir: Path, draw) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.6))
    draw(ax)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = out_dir / f"{name}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_report(a: Analysis, out_dir: Path, title: str) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    s = a.series
    tool, ref = s["/rig/PlantTool"], s.get("/machine/ControllerReference")
    pngs = []

    def path_plot(ax):
        ax.plot(tool["ToolX"], tool["ToolY"], label="tool centre (true)")
        if ref is not None:   # the controller sends (0, 0) until its reference starts where the tool is
            started = (ref["ToolRefX"] != 0.0) | (ref["ToolRefY"] != 0.0)
            ax.plot(ref["ToolRefX"][started], ref["ToolRefY"][started], "--", label="reference")
        ax.set(xlabel="radius x (m)", ylabel="height y (m)", title="tool-centre path")
        ax.set_aspect("equal", adjustable="datalim")
    pngs.append(_figure("path", out_dir, path_plot))

    if ref is not None:
        def velocity_plot(ax):
            for k in ("ToolVelRefX", "ToolVelRefY"):
                ax.plot(ref["t"], ref[k], label=k)
            ax.set(xlabel="t (s)", ylabel="m/s", title="reference velocity")
        pngs.append(_figure("velocity", out_dir, velocity_plot))
    if "/rig/PlantJoints" in s:
        def joints_plot(ax):
            j = s["/rig/PlantJoints"]
            for k in ("ShoulderAngle", "ElbowAngle", "ExtensionLength"):
                ax.plot(j["t"], j[k], label=f"{k} ({'m' if k == 'ExtensionLength' else 'rad'})")
            ax.set(xlabel="t (s)", title="joints")
        pngs.append(_figure("joints", out_dir, joints_plot))

    def pressure_plot(ax):
        for j in ("Shoulder", "Elbow", "Extension"):
            p = s.get(f"/machine/CylinderPressures_{j}")
            if p is not None:
                ax.plot(p["t"], p["PistonPressure"] / BAR, label=f"{j} piston")
                ax.plot(p["t"], p["RodPressure"] / BAR, ":", label=f"{j} rod")
        ax.set(xlabel="t (s)", ylabel="bar", title="cylinder pressures")
    pngs.append(_figure("pressures", out_dir, pressure_plot))

    def spool_plot(ax):
        for n in range(4):
            v = s.get(f"/rig/ValveInputs_{n}")
            if v is not None:
                ax.plot(v["t"], v["SpoolPosition"], label=f"valve {n}")
        ax.set(xlabel="t (s)", ylabel="fraction of stroke", title="spool positions")
    pngs.append(_figure("spools", out_dir, spool_plot))

    def load_plot(ax):
        for bus, (t, load) in a.bus_load.items():
            ax.step(t, 100 * load, where="post", label=bus)
        ax.set(xlabel="t (s)", ylabel="% of bitrate", title="bus load per second")
    pngs.append(_figure("busload", out_dir, load_plot))

    rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{v:.6g}</td></tr>" for k, v in a.metrics.items())
    images = "".join(f'<h3>{p.stem}</h3><img alt="{p.stem}" src="data:image/png;base64,'
                     f'{base64.b64encode(p.read_bytes()).decode()}">' for p in pngs)
    report = out_dir / "report.html"
    report.write_text(f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
                      f"</head><body><h1>{html.escape(title)}</h1><h2>metrics</h2><table>{rows}</table>"
                      f"<h2>plots</h2>{images}</body></html>")
    return [*pngs, report]
