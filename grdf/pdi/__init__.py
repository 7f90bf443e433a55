"""grdf.pdi package: Platoon Disposition Index (node graph, Dijkstra / 0-1 programme, figure)."""

from grdf.pdi.graph import (
    NODE_FREE,
    NODE_OTHER,
    NODE_PLATOON,
    PDIGraph,
    PDIParams,
    build_pdi_graph,
)
from grdf.pdi.plot import pdi_figure, plot_pdi
from grdf.pdi.solve import PDIResult, compute_pdi, pdi_dijkstra, pdi_milp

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
