"""Beyond the paper's n = 3 on three lanes: the cases over platoon size, lane count, cut-in
pressure and braking severity.

Each sweep varies one thing of a case's configuration; every point is one resumable
:func:`grdf.eval.runner.evaluate` directory, so a sweep is many evaluations on the same
seeds.  The figure shows each metric against the parameter, one line per method with its
95 % band (Wilson for rates, Student t for means).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from grdf.baselines.registry import make_controller
from grdf.errors import ConfigError
from grdf.eval.document import Table
from grdf.eval.report import LABELS, format_cell
from grdf.figures import plain_values, save_png
from grdf.sim.config import SimConfig

if TYPE_CHECKING:
    from matplotlib.figure import Figure

SweepValue = float  # the swept parameter's value (a count or a factor)


def with_platoon_size(cfg: SimConfig, n: SweepValue) -> SimConfig:
    """The case with an ``n``-vehicle platoon."""
    return dataclasses.replace(cfg, platoon=dataclasses.replace(cfg.platoon, size=int(n)))


def with_lanes(cfg: SimConfig, n: SweepValue) -> SimConfig:
    """The case on ``n`` lanes: the rightmost lane (Case 1: the congested merge lane) and the
    platoon's lane left of it keep their traffic, lanes further left copy the leftmost."""
    lanes = cfg.traffic.lanes
    k = int(n)
    new = (lanes[0],) * (k - 2) + (lanes[-2], lanes[-1])
    return dataclasses.replace(
        cfg, road=dataclasses.replace(cfg.road, lanes_count=k),
        traffic=dataclasses.replace(cfg.traffic, lanes=new),
        platoon=dataclasses.replace(cfg.platoon, lane=k - 2))


def with_cut_in_pressure(cfg: SimConfig, f: SweepValue) -> SimConfig:
    """Case 1 with ramp flow and merge-lane density scaled by ``f`` (within their limits)."""
    tr = cfg.traffic
    merge = dataclasses.replace(tr.lanes[-1], density=min(150.0, tr.lanes[-1].density * f))
    return dataclasses.replace(cfg, traffic=dataclasses.replace(
        tr, ramp_flow=min(3.0, tr.ramp_flow * f), lanes=(*tr.lanes[:-1], merge)))


def with_braking_severity(cfg: SimConfig, f: SweepValue) -> SimConfig:
    """Case 2 with the lead car's deceleration range scaled by ``f`` (at most 12 m/s^2)."""
    lo, hi = cfg.hard_brake.decel_range
    decel = (min(12.0, lo * f), min(12.0, hi * f))
    return dataclasses.replace(cfg, hard_brake=dataclasses.replace(cfg.hard_brake,
                                                                   decel_range=decel))


class Sweep(NamedTuple):
    """One parameter swept over values, for some of the cases."""

    name: str
    label: str  # x-axis label, with unit
    values: tuple[SweepValue, ...]
    scenarios: tuple[str, ...]
    apply: Callable[[SimConfig, SweepValue], SimConfig]


SWEEPS = (
    Sweep("size", "platoon size [vehicles]", (2, 3, 4, 5), ("cut-in", "hard-brake"),
          with_platoon_size),
    Sweep("lanes", "lanes [-]", (2, 3, 4), ("cut-in", "hard-brake"), with_lanes),
    Sweep("pressure", "cut-in pressure [x Case 1's ramp flow and merge-lane density]",
          (0.5, 1.0, 1.5), ("cut-in",), with_cut_in_pressure),
    Sweep("severity", "braking severity [x Case 2's 5-8 m/s^2]", (0.5, 1.0, 1.5),
          ("hard-brake",), with_braking_severity),
)
SWEEP_NAMES = tuple(s.name for s in SWEEPS)
FIGURE_METRICS = ("collision", "avg_speed", "min_ttc", "avg_distance", "formation_success",
                  "formation_time")


def why_not_runnable(method: str, cfg: SimConfig) -> str | None:
    """Why ``method`` cannot drive the configuration ``cfg`` (a trained method whose policy
    was trained for another platoon size or road: its observation or action space differs),
    or None when it can."""
    try:
        make_controller(method, cfg)
    except ConfigError as exc:
        return str(exc)
    return None


def runnable_methods(methods: Sequence[str], cfg: SimConfig) -> tuple[list[str], dict[str, str]]:
    """The methods of ``methods`` that can drive ``cfg``, and why each other one cannot."""
    why = {m: why_not_runnable(m, cfg) for m in methods}
    return [m for m in methods if why[m] is None], {m: w for m, w in why.items() if w}


def not_run_note(sweep: Sweep, scenario: str, skipped: dict[SweepValue, dict[str, str]]) -> str:
    """One sentence per method naming the values of ``sweep`` where it was not run."""
    at: dict[str, list[str]] = {}
    for value, methods in skipped.items():
        for m in methods:
            at.setdefault(m, []).append(f"{value:g}")
    if not at:
        return ""
    parts = [f"{m} at {', '.join(vals)}" for m, vals in at.items()]
    return (f"Not run ({scenario}, {sweep.name}): {'; '.join(parts)}. A policy fits only the "
            "observation and action spaces it was trained for (the shipped ones: a platoon of "
            "3, 2^(n-1) = 4 configurations); train one for another case with grdf train "
            "--env-config and evaluate it as method@policy.")


def point_dir(out: Path, sweep: Sweep, scenario: str, value: SweepValue) -> Path:
    """The evaluation directory of one point."""
    return out / sweep.name / scenario / f"{value:g}"


class Point(NamedTuple):
    """One evaluated point of a sweep: its value and the summary per method."""

    value: SweepValue
    summary: dict[str, dict[str, dict[str, Any]]]


def plot_sweep(sweep: Sweep, scenario: str, points: Sequence[Point], methods: Sequence[str],
               path: Path) -> Path:
    """Save :func:`sweep_figure` to ``path``."""
    return save_png(sweep_figure(sweep, scenario, points, methods), path)


def sweep_figure(sweep: Sweep, scenario: str, points: Sequence[Point],
                 methods: Sequence[str]) -> Figure:
    """Each metric against the parameter, one line per method with its 95 % band; a panel
    without any value says so."""
    from matplotlib.figure import Figure  # (not at import: the command line's help)

    fig = Figure(figsize=(11, 6.2), dpi=110)
    axes = fig.subplots(2, 3).ravel()
    x = np.array([p.value for p in points], dtype=float)
    pad = 0.05 * max(float(np.ptp(x)), 1.0)
    for ax, metric in zip(axes, FIGURE_METRICS):
        shown = False
        for m in methods:
            s = [p.summary[m][metric] for p in points]
            mean = np.array([np.nan if v["mean"] is None else v["mean"] for v in s], float)
            low = np.array([np.nan if v["low"] is None else v["low"] for v in s], float)
            high = np.array([np.nan if v["high"] is None else v["high"] for v in s], float)
            (line,) = ax.plot(x, mean, "o-", ms=3, label=m)
            ax.fill_between(x, low, high, color=line.get_color(), alpha=0.18, lw=0)
            shown = shown or bool(np.isfinite(mean).any())
        if not shown:  # e.g. formation times where no method split the platoon
            ax.text(0.5, 0.5, "no episode gave a value", transform=ax.transAxes,
                    ha="center", va="center", fontsize=8, color="0.4")
            ax.set_yticks([])
        ax.set_title(LABELS[metric], fontsize=8)
        ax.set_xlabel(sweep.label, fontsize=7)
        ax.set_xlim(float(x.min()) - pad, float(x.max()) + pad)
        ax.set_xticks(x)
        plain_values(ax)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{scenario}: sweep of {sweep.name} (95 % bands)", fontsize=9)
    fig.tight_layout()
    return fig


def sweep_table(points: Sequence[Point], methods: Sequence[str]) -> Table:
    """One row per (value, method), the figure's metrics as columns."""
    rows = [[f"{p.value:g}", m, *[format_cell({**p.summary[m][k], "paper": None})
                                  for k in FIGURE_METRICS]]
            for p in points for m in methods]
    return Table(["value", "method", *[LABELS[k] for k in FIGURE_METRICS]], rows)
