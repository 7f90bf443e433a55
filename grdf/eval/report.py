"""Aggregate per-episode records: estimates with 95 % confidence intervals, tables, plots."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from grdf.eval.paper import paper_value
from grdf.eval.stats import Interval, finite, t_interval, wilson_interval
from grdf.figures import plain_values, save_png
from grdf.run_files import write_text_replacing

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Records = Sequence[dict[str, Any]]


def episode_rate(key: str) -> Callable[[Records], Interval]:
    """Share of episodes with ``key`` = 1, Wilson interval."""
    def agg(records: Records) -> Interval:
        v = finite(r.get(key) for r in records)
        return wilson_interval(int(round(float(v.sum()))), int(v.size))
    return agg


def episode_mean(key: str) -> Callable[[Records], Interval]:
    """Mean of ``key`` over episodes, Student t interval."""
    def agg(records: Records) -> Interval:
        return t_interval(r.get(key) for r in records)
    return agg


def formation_times(records: Records, *, censored: bool | None = None) -> np.ndarray:
    """Formation times [s] of every split of ``records`` (only the censored ones, only the
    restored ones, or all for ``censored`` None)."""
    return np.array([t for r in records
                     for t, c in zip(r.get("formation_times") or [],
                                     r.get("formation_censored") or [])
                     if censored is None or c == censored], dtype=float)


def formation_success(records: Records) -> Interval:
    """Pooled share of splits restored within the window among those decided (restored in
    it, or not and the window seen whole), Wilson interval over the decided splits."""
    ok = sum(int(r.get("formation_successes") or 0) for r in records)
    failed = sum(int(r.get("formation_failures") or 0) for r in records)
    return wilson_interval(ok, ok + failed)


def censored_count(records: Records) -> Interval:
    """Number of splits still open at the end of their episode (no interval)."""
    n = int(formation_times(records, censored=True).size)
    return Interval(float(n), float("nan"), float("nan"), n, "count")


class Row(NamedTuple):
    """One metric of the table: its key, label, and how it pools a method's episodes."""

    key: str
    label: str
    aggregate: Callable[[Records], Interval]


ROWS = (
    Row("collision", "collision rate", episode_rate("collision")),
    Row("avg_speed", "average speed [m/s]", episode_mean("avg_speed")),
    Row("min_ttc", "minimum TTC [s]", episode_mean("min_ttc")),
    Row("avg_distance", "average distance [m]", episode_mean("avg_distance")),
    Row("reorganisations", "reorganisations / episode", episode_mean("reorganisations")),
    Row("formation_success", "formation success rate (pooled splits)", formation_success),
    Row("formation_time", "formation time, restored splits [s]",
        lambda rs: t_interval(formation_times(rs, censored=False))),
    Row("formation_time_all", "formation time, all splits, censored ones at the end (≥) [s]",
        lambda rs: t_interval(formation_times(rs))),
    Row("formation_censored", "splits open at the episode's end (censored)", censored_count),
    Row("decided_splits", "splits decided / episode (the method's log)",
        episode_mean("decided_splits")),
    Row("decided_formation_time", "formation time as decided, completed [s]",
        lambda rs: t_interval([t for r in rs for t in r.get("decided_formation_times") or []])),
    Row("cut_ins", "cut-ins / episode", episode_mean("cut_ins")),
    Row("lane_changes_per_vehicle", "lane changes / vehicle",
        episode_mean("lane_changes_per_vehicle")),
    Row("rms_jerk", "RMS jerk [m/s^3]", episode_mean("rms_jerk")),
)
LABELS = {r.key: r.label for r in ROWS}
INTERVAL_NAMES = {"t": "mean ± Student t", "wilson": "share [Wilson]", "count": "total"}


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
    write_text_replacing(path, json.dumps(json_safe(value), indent=2, allow_nan=False) + "\n")


def summarise_records(records: list[dict[str, Any]], methods: Sequence[str], scenario: str
                      ) -> dict[str, dict[str, dict[str, Any]]]:
    """{method: {metric: {mean, low, high, n, interval, paper}}} plus an ``episodes`` entry."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for m in methods:
        rs = [r for r in records if r["method"] == m]
        out[m] = {}
        for row in ROWS:
            s = row.aggregate(rs)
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
    if s["interval"] == "count":
        cell = f"{s['n']}"
    elif s["interval"] == "wilson":
        cell = f"{_fmt(s['mean'])} [{_fmt(s['low'], 2)}, {_fmt(s['high'], 2)}]"
    else:
        half = None if s["high"] is None else s["high"] - s["mean"]
        cell = f"{_fmt(s['mean'])} ± {_fmt(half)}"
    if s["paper"] is not None:
        cell += f" (paper {s['paper']:g})"
    return cell


def table_rows(summary: dict[str, dict[str, dict[str, Any]]], methods: Sequence[str]
               ) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the table: one row per metric, per method its estimate and 95 %
    interval (the interval column says which), the paper's value beside it."""
    header = ["metric", "interval (95 %)", *methods]
    rows = []
    for row in ROWS:
        kind = summary[methods[0]][row.key]["interval"]
        rows.append([row.label, INTERVAL_NAMES[kind],
                     *[format_cell(summary[m][row.key]) for m in methods]])
    rows.append(["episodes", "", *[str(summary[m]["episodes"]["n"]) for m in methods]])
    return header, rows


def format_table(summary: dict[str, dict[str, dict[str, Any]]], methods: Sequence[str]) -> str:
    """The table of :func:`table_rows` as Markdown."""
    header, rows = table_rows(summary, methods)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


DISTRIBUTIONS = (("avg_speed", "box"), ("min_ttc", "box"), ("avg_distance", "violin"),
                 ("formation_time", "violin"))  # the paper's box and violin plots


def plot_distributions(records: list[dict[str, Any]], methods: Sequence[str], out_dir: Path,
                       scenario: str) -> list[Path]:
    """Box plots (average speed, minimum TTC) and violin plots (average distance,
    formation time of every split, censored ones marked x at their lower bound): one PNG per
    metric (:func:`distribution_figure`), methods side by side, as in the paper."""
    paths = []
    for metric, kind in DISTRIBUTIONS:
        p = out_dir / f"{kind}_{metric}.png"
        save_png(distribution_figure(records, methods, metric, kind, scenario), p)
        paths.append(p)
    return paths


def distribution_figure(records: list[dict[str, Any]], methods: Sequence[str], metric: str,
                        kind: str, scenario: str) -> Figure:
    """One metric's box (``kind="box"``) or violin plot, one slot per method ("no data" in
    the slot of a method without a value)."""
    per = [[r for r in records if r["method"] == m] for m in methods]
    if metric == "formation_time":
        data = [formation_times(rs) for rs in per]
    else:
        data = [finite(r.get(metric) for r in rs) for rs in per]
    from matplotlib.figure import Figure  # (not at import: the command line's help)

    fig = Figure(figsize=(4.5, 3.4), dpi=130)
    ax = fig.add_subplot(1, 1, 1)
    pos = np.arange(1, len(methods) + 1)
    nonempty = [i for i, d in enumerate(data) if d.size]
    if kind == "box" and nonempty:
        ax.boxplot([data[i] for i in nonempty], positions=pos[nonempty], widths=0.5)
    elif nonempty:
        ax.violinplot([data[i] for i in nonempty], positions=pos[nonempty], showmedians=True)
    if metric == "formation_time":
        cens = [formation_times(rs, censored=True) for rs in per]
        if any(c.size for c in cens):
            ax.plot(np.concatenate([np.full(c.size, p) for c, p in zip(cens, pos)]),
                    np.concatenate(cens), "x", color="k", ms=4,
                    label="censored at the episode's end")
            ax.legend(fontsize=6, loc="upper right")
    for i in range(len(methods)):
        if not data[i].size:
            ax.text(pos[i], 0.5, "no data", transform=ax.get_xaxis_transform(), ha="center")
    ax.set_xticks(pos, list(methods))
    ax.set_xlim(0.5, len(methods) + 0.5)  # every method's slot whole, with or without data
    plain_values(ax)
    ax.set_ylabel("formation time [s]" if metric == "formation_time" else LABELS[metric])
    ax.set_title(f"{scenario}: {ax.get_ylabel()}", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
