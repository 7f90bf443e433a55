"""Aggregate per-episode records: estimates with 95 % confidence intervals, tables, plots."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from matplotlib.figure import Figure

from grdf.eval.paper import paper_value
from grdf.eval.stats import Interval, finite, t_interval, wilson_interval


class Row(NamedTuple):
    """One metric of the table: its record field, label, and how episodes are pooled."""

    key: str
    label: str
    kind: str  # "rate": a 0/1 per episode, Wilson; "mean": mean over episodes, Student t


ROWS = (
    Row("collision", "collision rate", "rate"),
    Row("avg_speed", "average speed [m/s]", "mean"),
    Row("min_ttc", "minimum TTC [s]", "mean"),
    Row("avg_distance", "average distance [m]", "mean"),
    Row("reorganisations", "reorganisations / episode", "mean"),
    Row("formation_success", "formation success rate", "mean"),
    Row("formation_time", "formation time [s]", "mean"),
    Row("cut_ins", "cut-ins / episode", "mean"),
    Row("lane_changes_per_vehicle", "lane changes / vehicle", "mean"),
    Row("rms_jerk", "RMS jerk [m/s^3]", "mean"),
)
LABELS = {r.key: r.label for r in ROWS}
INTERVAL_NAMES = {"t": "mean ± Student t", "wilson": "share [Wilson]"}


def aggregate(row: Row, records: Sequence[dict[str, Any]]) -> Interval:
    """The estimate and 95 % interval of one metric over one method's episode records."""
    values = [r.get(row.key) for r in records]
    if row.kind == "rate":
        v = finite(values)
        return wilson_interval(int(round(float(v.sum()))), int(v.size))
    return t_interval(values)


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json(path: Path, value: Any) -> None:
    """Write ``value`` as strict JSON (non-finite numbers as null)."""
    path.write_text(json.dumps(json_safe(value), indent=2, allow_nan=False) + "\n")


def summarise_records(records: list[dict[str, Any]], methods: Sequence[str], scenario: str
                      ) -> dict[str, dict[str, dict[str, Any]]]:
    """{method: {metric: {mean, low, high, n, interval, paper}}} plus an ``episodes`` entry."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for m in methods:
        rs = [r for r in records if r["method"] == m]
        out[m] = {}
        for row in ROWS:
            s = aggregate(row, rs)
            out[m][row.key] = {"mean": s.mean, "low": s.low, "high": s.high, "n": s.n,
                               "interval": s.method, "paper": paper_value(scenario, m, row.key)}
        out[m]["episodes"] = {"mean": float(len(rs)), "low": None, "high": None, "n": len(rs),
                              "interval": None, "paper": None}
    return out


def _fmt(x: float | None, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}f}"


def format_cell(s: dict[str, Any]) -> str:
    """'mean ± half' (Student t) or 'share [low, high]' (Wilson), then the paper's value."""
    if s["interval"] == "wilson":
        cell = f"{_fmt(s['mean'])} [{_fmt(s['low'], 2)}, {_fmt(s['high'], 2)}]"
    else:
        half = None if s["high"] is None else s["high"] - s["mean"]
        cell = f"{_fmt(s['mean'])} ± {_fmt(half)}"
    if s["paper"] is not None:
        cell += f" (paper {s['paper']:g})"
    return cell


def format_table(summary: dict[str, dict[str, dict[str, Any]]], methods: Sequence[str]) -> str:
    """Markdown table: one row per metric, per method its estimate and 95 % interval (the
    interval column says which), the paper's value beside it."""
    head = "| metric | interval (95 %) | " + " | ".join(methods) + " |"
    rows = [head, "|---|---|" + "---|" * len(methods)]
    for row in ROWS:
        kind = summary[methods[0]][row.key]["interval"]
        cells = [format_cell(summary[m][row.key]) for m in methods]
        rows.append(f"| {row.label} | {INTERVAL_NAMES[kind]} | " + " | ".join(cells) + " |")
    n = [str(summary[m]["episodes"]["n"]) for m in methods]
    rows.append("| episodes | | " + " | ".join(n) + " |")
    return "\n".join(rows)


def plot_distributions(records: list[dict[str, Any]], methods: Sequence[str], out_dir: Path,
                       scenario: str) -> list[Path]:
    """Box plots (average speed, minimum TTC) and violin plots (average distance,
    formation time): one PNG per metric, methods side by side, as in the paper."""
    paths = []
    for metric, kind in (("avg_speed", "box"), ("min_ttc", "box"), ("avg_distance", "violin"),
                         ("formation_time", "violin")):
        data = [finite(r.get(metric) for r in records if r["method"] == m) for m in methods]
        fig = Figure(figsize=(4.5, 3.4), dpi=130)
        ax = fig.add_subplot(1, 1, 1)
        pos = np.arange(1, len(methods) + 1)
        nonempty = [i for i, d in enumerate(data) if d.size]
        if kind == "box" and nonempty:
            ax.boxplot([data[i] for i in nonempty], positions=pos[nonempty], widths=0.5)
        elif nonempty:
            ax.violinplot([data[i] for i in nonempty], positions=pos[nonempty], showmedians=True)
        for i in range(len(methods)):
            if not data[i].size:
                ax.text(pos[i], 0.5, "no data", transform=ax.get_xaxis_transform(), ha="center")
        ax.set_xticks(pos, list(methods))
        ax.set_ylabel(LABELS[metric])
        ax.set_title(f"{scenario}: {LABELS[metric]}", fontsize=9)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        p = out_dir / f"{kind}_{metric}.png"
        fig.savefig(p)
        paths.append(p)
    return paths
