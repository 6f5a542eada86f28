"""A sweep's results on disk: the table (CSV always, Parquet too), a plot per swept key and a page beside them.

A row is flattened into columns: the swept parameters (as given), every
scalar metric (lists as JSON text), `passed.<bound>` per bound, `ok`, `error`,
`wall_time_s` and `mcap`. Each plot shows every scalar metric against one
swept key, worst (largest: every bound is an upper bound) over the seeds, one
line per combination of the other swept keys.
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


def plot_key(rows: list[dict], key: str, keys: list[str], path: Path) -> None:
    """Every scalar metric against `key`, worst over seeds, one line per combination of the other `keys`."""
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


def write_page(rows: list[dict], totals: dict, images: list[Path], out_dir: Path, title: str) -> Path:
    """index.html: the summary, the plots and the table of runs."""
    flat = [flat_row(r) for r in rows]
    columns = list(dict.fromkeys(k for r in flat for k in r if k != "mcap"))
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_shown(r.get(c)))}</td>" for c in columns) + "</tr>"
                   for r in flat)
    counts = ", ".join(f"{k.replace('_', ' ')}: {v}" for k, v in totals.items() if k != "worst")
    pictures = "".join(f'<p><img src="{html.escape(p.name)}" alt="{html.escape(p.stem)}"></p>' for p in images)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            "<style>body{font-family:sans-serif}table{border-collapse:collapse;font-size:12px}"
            "td,th{border:1px solid #ccc;padding:2px 6px}</style></head><body>"
            f"<h1>{html.escape(title)}</h1><p>{html.escape(counts)}</p>{pictures}"
            f"<table><tr>{head}</tr>{body}</table></body></html>")
    path = out_dir / "index.html"
    path.write_text(page)
    return path


def _shown(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)
