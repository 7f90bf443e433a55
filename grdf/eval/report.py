"""Aggregate per-episode records: means with 95 % confidence intervals, tables, plots."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from matplotlib.figure import Figure
from scipy import stats

from grdf.eval.metrics import METRICS
from grdf.eval.paper import paper_value

LABELS = {
    "collision": "collision rate", "avg_speed": "average speed [m/s]",
    "min_ttc": "minimum TTC [s]", "avg_distance": "average distance [m]",
    "reorganisations": "reorganisations / episode", "formation_success": "formation success rate",
    "formation_time": "formation time [s]", "cut_ins": "cut-ins / episode",
    "lane_changes_per_vehicle": "lane changes / vehicle", "rms_jerk": "RMS jerk [m/s^3]",
}


class Stat(NamedTuple):
    """Mean and 95 % confidence half-width of one metric over episodes."""

    mean: float
    ci95: float  # half-width, Student t
    n: int  # episodes with a defined value


def mean_ci(values: list[float]) -> Stat:
    """Mean and 95 % Student-t confidence half-width, NaNs dropped."""
    v = np.asarray([x for x in values if x is not None and not math.isnan(x)], dtype=float)
    if v.size == 0:
        return Stat(float("nan"), float("nan"), 0)
    if v.size == 1:
        return Stat(float(v[0]), float("nan"), 1)
    half = float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return Stat(float(v.mean()), half, int(v.size))


def summarise_records(records: list[dict[str, Any]], methods: list[str], scenario: str
                      ) -> dict[str, dict[str, dict[str, Any]]]:
    """{method: {metric: {mean, ci95, n, paper}}}."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for m in methods:
        rs = [r for r in records if r["method"] == m]
        out[m] = {}
        for k in METRICS:
            s = mean_ci([r.get(k, float("nan")) for r in rs])
            out[m][k] = {"mean": s.mean, "ci95": s.ci95, "n": s.n,
                         "paper": paper_value(scenario, m, k)}
        out[m]["episodes"] = {"mean": float(len(rs)), "ci95": 0.0, "n": len(rs), "paper": None}
    return out


def _fmt(x: float | None, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{x:.{digits}f}"


def format_table(summary: dict[str, dict[str, dict[str, Any]]], methods: list[str]) -> str:
    """Markdown table: one row per metric, per method 'mean ± ci (paper)'."""
    head = "| metric | " + " | ".join(methods) + " |"
    sep = "|---|" + "---|" * len(methods)
    rows = [head, sep]
    for k in METRICS:
        cells = []
        for m in methods:
            s = summary[m][k]
            cell = f"{_fmt(s['mean'])} ± {_fmt(s['ci95'])}"
            if s["paper"] is not None:
                cell += f" (paper {s['paper']:g})"
            cells.append(cell)
        rows.append(f"| {LABELS[k]} | " + " | ".join(cells) + " |")
    n = [str(summary[m]["episodes"]["n"]) for m in methods]
    rows.append("| episodes | " + " | ".join(n) + " |")
    return "\n".join(rows)


def plot_distributions(records: list[dict[str, Any]], methods: list[str], out_dir: Path,
                       scenario: str) -> list[Path]:
    """Box plots (average speed, minimum TTC) and violin plots (average distance,
    formation time): one PNG per metric, methods side by side, as in the paper."""
    paths = []
    for metric, kind in (("avg_speed", "box"), ("min_ttc", "box"), ("avg_distance", "violin"),
                         ("formation_time", "violin")):
        data = [np.array([r[metric] for r in records if r["method"] == m
                          and r.get(metric) is not None and not math.isnan(r[metric])])
                for m in methods]
        fig = Figure(figsize=(4.5, 3.4), dpi=130)
        ax = fig.add_subplot(1, 1, 1)
        pos = np.arange(1, len(methods) + 1)
        nonempty = [i for i, d in enumerate(data) if d.size]
        if kind == "box":
            ax.boxplot([data[i] for i in nonempty], positions=pos[nonempty], widths=0.5)
        elif nonempty:
            ax.violinplot([data[i] for i in nonempty], positions=pos[nonempty], showmedians=True)
        for i in range(len(methods)):
            if not data[i].size:
                ax.text(pos[i], 0.5, "no data", transform=ax.get_xaxis_transform(), ha="center")
        ax.set_xticks(pos, methods)
        ax.set_ylabel(LABELS[metric])
        ax.set_title(f"{scenario}: {LABELS[metric]}", fontsize=9)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        p = out_dir / f"{kind}_{metric}.png"
        fig.savefig(p)
        paths.append(p)
    return paths
