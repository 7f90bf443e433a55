"""grdf.pdi package: Platoon Disposition Index (node graph, Dijkstra / 0-1 programme, figure)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from grdf.lazy import lazy_attributes
from grdf.pdi.graph import (
    NODE_FREE,
    NODE_OTHER,
    NODE_PLATOON,
    PDIGraph,
    PDIParams,
    build_pdi_graph,
)
from grdf.pdi.solve import PDIResult, compute_pdi, pdi_dijkstra, pdi_milp

if TYPE_CHECKING:
    from grdf.pdi.plot import pdi_figure, plot_pdi

_FIGURES = {"pdi_figure": "grdf.pdi.plot", "plot_pdi": "grdf.pdi.plot"}

__all__ = [
    "NODE_FREE",
    "NODE_OTHER",
    "NODE_PLATOON",
    "PDIGraph",
    "PDIParams",
    "PDIResult",
    "build_pdi_graph",
    "compute_pdi",
    "pdi_dijkstra",
    "pdi_figure",
    "pdi_milp",
    "plot_pdi",
]

__getattr__ = lazy_attributes(__name__, _FIGURES)  # the figures load matplotlib when used
