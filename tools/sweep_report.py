"""A sweep's results on disk: the table (CSV always, Parquet too), a plot per swept key and a page beside them.

A row is flattened into columns: the swept parameters (as given), every
scalar metric (lists as JSON text), `passed.<bound>` per bound, `ok`, `error`,
`wall_time_s` and `mcap`. Each plot shows every scalar metric against one
swept key, worst (largest: every bound is an upper bound) over the seeds, one
line per combination of the other swept keys, the scenario's bound as a red
dashed line; a sweep over seeds also gets the spread of every metric over
them. The page colours the failed runs' rows, links each kept recording and
keeps its table inside the window.
"""

from __future__ import annotations

import csv
import html
import json
import math
from collections import defaultdict
from pathlib import Path

MAX_LINES = 8   # combinations of the other keys drawn per plot


def flat_row(row: dict) -> dict:
    flat = dict(row["params"])
    for key, value in row.get("metrics", {}).items():
        flat[key] = json.dumps(value) if isinstance(value, list | dict) else value
    for key, ok in row.get("passed", {}).items():
        flat[f"passed.{key}"] = ok
    flat.update(ok=row["ok"], error=row["error"], wall_time_s=row.get("wall_time_s"), mcap=row.get("mcap"))
    return flat


def summary(rows: list[dict]) -> dict:
    """Counts, and the worst value of every scalar metric over the runs that ran."""
    worst: dict[str, float] = {}
    for row in rows:
        for key, value in row.get("metrics", {}).items():
            if isinstance(value, int | float) and math.isfinite(value):
                worst[key] = max(worst.get(key, -math.inf), value)
    errors = sum(row["error"] is not None for row in rows)
    passed = sum(row["ok"] for row in rows)
    return {"runs": len(rows), "passed": passed, "failed_bounds": len(rows) - passed - errors, "errors": errors,
            "worst": worst}


def write_tables(rows: list[dict], out_dir: Path) -> list[Path]:
    """results.csv and results.parquet in `out_dir`, one row per run; the paths written."""
    flat = [flat_row(r) for r in rows]
    columns = list(dict.fromkeys(k for r in flat for k in r))
    csv_path = out_dir / "results.csv"
    with csv_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, columns)
        writer.writeheader()
        writer.writerows(flat)
    import pyarrow as pa  # only where a table is written
    import pyarrow.parquet as pq
    parquet_path = out_dir / "results.parquet"
    table = pa.table({c: pa.array([_cell(r.get(c)) for r in flat]) for c in columns})
    pq.write_table(table, parquet_path)
    return [csv_path, parquet_path]


def _cell(value):
    """A column's cell, typed consistently: numbers as floats, text as text, missing as null."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    return float(value)


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _scalar_metrics(rows: list[dict]) -> list[str]:
    keys = dict.fromkeys(k for r in rows for k, v in r.get("metrics", {}).items()
                         if isinstance(v, int | float) and not isinstance(v, bool))
    return [k for k in keys if any(math.isfinite(r["metrics"].get(k, math.nan)) for r in rows)]


def _worst_over_seeds(rows: list[dict], metric: str, key: str, others: list[str]) -> dict[tuple, dict[str, float]]:
    """combination of the `others` keys' values → `key`'s value → the largest finite `metric` over the seeds."""
    worst: dict[tuple, dict[str, float]] = defaultdict(dict)
    for r in rows:
        value = r["metrics"].get(metric, math.nan)
        group, x = tuple(r["params"].get(k, "") for k in others), r["params"][key]
        if math.isfinite(value):
            worst[group][x] = max(worst[group].get(x, -math.inf), value)
    return worst


def _bound(ax, bounds: dict[str, float], metric: str) -> None:
    if metric in bounds:
        ax.axhline(bounds[metric], color="tab:red", ls="--", lw=1, label="bound")


def plot_seeds(rows: list[dict], keys: list[str], bounds: dict[str, float], path: Path) -> None:
    """Every scalar metric's values over the seeds, a column of points per combination of the swept `keys`."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ran = [r for r in rows if r["error"] is None]
    metrics = _scalar_metrics(ran)
    others = [k for k in keys if k != "seed"]
    groups = list(dict.fromkeys(tuple(r["params"].get(k, "") for k in others) for r in ran))[:MAX_LINES]
    cols, rows_n = min(3, max(1, len(metrics))), max(1, math.ceil(len(metrics) / 3))
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.5 * cols, 3.2 * rows_n), squeeze=False)
    for ax, metric in zip(axes.flat, metrics, strict=False):
        for i, group in enumerate(groups):
            values = [r["metrics"][metric] for r in ran if tuple(r["params"].get(k, "") for k in others) == group
                      and math.isfinite(r["metrics"].get(metric, math.nan))]
            ax.plot([i + 0.06 * (j % 5 - 2) for j in range(len(values))], values, "o", ms=3, alpha=0.7)
        _bound(ax, bounds, metric)
        ax.set_title(f"{metric} over the seeds", fontsize=9)
        ax.set_xticks(range(len(groups)), [", ".join(f"{k}={v}" for k, v in zip(others, g, strict=True)) or "all"
                                           for g in groups], fontsize=7)
        ax.set_xlim(-0.5, len(groups) - 0.5)
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_key(rows: list[dict], key: str, keys: list[str], path: Path, bounds: dict[str, float] | None = None) -> None:
    """Every scalar metric against `key`, worst over seeds, one line per combination of the other `keys`; the
    bounds as red dashed lines."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ran = [r for r in rows if r["error"] is None]
    metrics = _scalar_metrics(ran)
    others = [k for k in keys if k not in (key, "seed")]
    values = list(dict.fromkeys(r["params"][key] for r in ran))
    numeric = all(_number(v) is not None for v in values)
    xs = {v: (_number(v) if numeric else float(i)) for i, v in enumerate(values)}
    cols, rows_n = min(3, max(1, len(metrics))), max(1, math.ceil(len(metrics) / 3))
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.5 * cols, 3.2 * rows_n), squeeze=False)
    for ax, metric in zip(axes.flat, metrics, strict=False):
        for group, points in list(_worst_over_seeds(ran, metric, key, others).items())[:MAX_LINES]:
            order = sorted(points, key=xs.get)
            label = ", ".join(f"{k}={v}" for k, v in zip(others, group, strict=True)) or None
            ax.plot([xs[x] for x in order], [points[x] for x in order], "o-", label=label)
        _bound(ax, bounds or {}, metric)
        ax.set_title(metric, fontsize=9)
        ax.set_xlabel(key)
        if not numeric:
            ax.set_xticks(list(xs.values()), values, fontsize=7)
    if others and metrics:
        axes.flat[0].legend(fontsize=6)
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


PAGE_STYLE = ("body{font-family:sans-serif;margin:1rem}img{max-width:100%}.runs{overflow-x:auto;max-width:100%}"
              "table{border-collapse:collapse;font-size:11px}td,th{border:1px solid #ccc;padding:2px 4px}"
              "th{max-width:7rem;word-break:break-word}td.n{text-align:right;white-space:nowrap}"
              "tr.FAIL td{background:#f9d0d0}tr.pass td{background:#eef9ee}")


def write_page(rows: list[dict], totals: dict, images: list[Path], out_dir: Path, title: str) -> Path:
    """index.html: the summary, the plots and the table of runs (a failed run's row red, its kept recording
    linked)."""
    flat = [flat_row(r) for r in rows]
    columns = list(dict.fromkeys(k for r in flat for k in r if k != "mcap"))
    head = "".join(f"<th>{html.escape(c).replace('_', '_<wbr>').replace('.', '.<wbr>')}</th>"
                   for c in [*columns, "recording"])
    body = "".join(f"<tr class='{'pass' if r['ok'] else 'FAIL'}'>" + "".join(
        f"<td class='{'n' if isinstance(r.get(c), float) else ''}'>{html.escape(_shown(r.get(c)))}</td>"
        for c in columns) + f"<td>{_link(r.get('mcap'), out_dir)}</td></tr>" for r in flat)
    counts = ", ".join(f"{k.replace('_', ' ')}: {v}" for k, v in totals.items() if k != "worst")
    pictures = "".join(f'<p><img src="{html.escape(p.name)}" alt="{html.escape(p.stem)}"></p>' for p in images)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{PAGE_STYLE}</style></head><body>"
            f"<h1>{html.escape(title)}</h1><p>{html.escape(counts)}</p>{pictures}"
            f"<div class='runs'><table><tr>{head}</tr>{body}</table></div></body></html>")
    path = out_dir / "index.html"
    path.write_text(page)
    return path


def _link(mcap: str | None, out_dir: Path) -> str:
    """A link to a kept recording, relative to the page."""
    if not mcap:
        return ""
    target = Path(mcap)
    try:
        href = target.resolve().relative_to(out_dir.resolve()).as_posix()
    except ValueError:
        href = target.resolve().as_uri()
    return f"<a href='{html.escape(href)}'>{html.escape(target.name)}</a>"


def _shown(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)
