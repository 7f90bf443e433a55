"""Figure of the PDI node graph and its shortest path (the paper's PDI calculation figure)."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from grdf.figures import png_writer
from grdf.pdi.graph import NODE_FREE, NODE_OTHER, NODE_PLATOON, PDIGraph
from grdf.pdi.solve import PDIResult

__all__ = ["pdi_figure", "plot_pdi"]

_STYLE = {
    NODE_FREE: dict(c="white", edgecolors="grey", marker="o", s=28, label="free node"),
    NODE_PLATOON: dict(c="tab:blue", edgecolors="navy", marker="s", s=60, label="platoon vehicle"),
    NODE_OTHER: dict(
        c="tab:red", edgecolors="darkred", marker="X", s=70, label="infeasible (other)"
    ),
}


def pdi_figure(
    graph: PDIGraph,
    result: PDIResult | None = None,
    title: str | None = None,
    show_weights: bool = False,
) -> Figure:
    """Lanes, nodes (free / platoon / infeasible), faint edges and the bold PDI path, with
    equal metres on both axes."""
    w = graph.lane_width
    x0 = float(graph.node_x.min()) - 5.0
    x1 = float(graph.node_x.max()) + 5.0
    width = max(6.0, min(16.0, (x1 - x0) / 8.0))
    y_span = graph.lanes_count * w
    fig = Figure(figsize=(width, 0.9 * width * y_span / (x1 - x0) + 1.3), dpi=120,
                 layout="constrained")  # fmt: skip
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for k in range(graph.lanes_count + 1):
        yk = (k - 0.5) * w
        ax.axhline(yk, color="black", lw=1.0, ls="-" if k in (0, graph.lanes_count) else "--")

    xy = np.column_stack([graph.node_x, graph.node_y])
    _draw_edges(ax, graph, xy, show_weights)
    _draw_nodes(ax, graph, xy)

    label = "PDI"
    if result is not None and len(result.path) > 1:
        p = xy[np.asarray(result.path)]
        ax.plot(p[:, 0], p[:, 1], color="tab:orange", lw=3.0, zorder=2, label="shortest path")
    if result is not None:
        label = (
            f"PDI = {result.value:.3f}"
            if np.isfinite(result.value)
            else f"PDI = inf ({result.reason})"
        )
        label += f"  [{result.solver}]"
    ax.set_xlim(x0, x1)
    ax.set_ylim((graph.lanes_count - 0.5) * w, -0.5 * w)  # lane 0 (leftmost) on top
    ax.set_aspect("equal")  # metres on both axes at one scale
    ax.set_yticks(np.arange(graph.lanes_count) * w)  # the lane centres
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or label)
    fig.legend(loc="outside lower center", fontsize=7, ncol=4, frameon=False)
    return fig


def _draw_edges(ax: Axes, graph: PDIGraph, xy: np.ndarray, show_weights: bool) -> None:
    """Every undirected edge once, faint (with its weight ED when ``show_weights``)."""
    once = graph.edge_i < graph.edge_j
    segs = np.stack([xy[graph.edge_i[once]], xy[graph.edge_j[once]]], axis=1)
    ax.add_collection(
        LineCollection(list(segs), colors="grey", linewidths=0.6, alpha=0.5, zorder=1)
    )
    if show_weights:
        mid = segs.mean(axis=1)
        for (mx, my), wt in zip(mid, graph.edge_w[once], strict=True):
            ax.text(mx, my, f"{wt:.1f}", fontsize=5, color="grey", ha="center", va="center")


def _draw_nodes(ax: Axes, graph: PDIGraph, xy: np.ndarray) -> None:
    """Nodes by kind (free / platoon / infeasible), platoon nodes numbered from the leader."""
    for kind, style in _STYLE.items():
        sel = graph.node_kind == kind
        if np.any(sel):
            ax.scatter(graph.node_x[sel], graph.node_y[sel], zorder=3, linewidths=1.0, **style)  # type: ignore[arg-type]
    for v, node in enumerate(graph.platoon_nodes.tolist()):
        ax.annotate(
            str(v), xy[node], textcoords="offset points", xytext=(0, 7), ha="center", fontsize=8
        )


plot_pdi = png_writer(pdi_figure)
