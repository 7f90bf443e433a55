"""Shortest feasible path on the PDI graph: Dijkstra and the paper's 0-1 programme (Eq. 28-29).

PDI = equivalent length (sum of ED, Eq. 27) of the shortest path from the leader's node to the
last member's node avoiding infeasible nodes (their edges are already dropped by the graph),
visiting the graph's waypoints in order (every member with ``PDIParams.through_members``, the
default - see grdf/pdi/graph.py; the path is then the concatenation of the shortest legs).

* :func:`pdi_dijkstra`: scipy.sparse.csgraph.dijkstra from the start node (``backend='scipy'``)
  or a plain binary-heap Dijkstra on the small graph (``backend='heap'``, faster for the few
  tens of nodes a platoon graph has - see benchmarks/pdi.py).
* :func:`pdi_milp`: Eq. 28 min sum ED_e u_e over binary u_e per directed edge, Eq. 29 flow
  conservation: out(start) = 1, in(start) = 0, in(end) = 1, out(end) = 0, in = out elsewhere;
  solved by HiGHS through scipy.optimize.milp.  With positive weights the optimum is a simple
  path (a cycle would only add cost), so both methods give the same length.

An unreachable end gives ``value = inf`` and a non-empty ``reason``; no exception is raised.
"""

from __future__ import annotations

import heapq
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from grdf.errors import ConfigError, check_range
from grdf.pdi.graph import PDIGraph, PDIParams, build_pdi_graph

__all__ = ["PDIResult", "compute_pdi", "pdi_dijkstra", "pdi_milp"]

REASON_UNREACHABLE = "end node unreachable"


class PDIResult(NamedTuple):
    """PDI value (inf when unreachable), node path start..end, reason ('' when ok), solver."""

    value: float
    path: tuple[int, ...]
    reason: str
    solver: str


def _legs(graph: PDIGraph) -> list[tuple[int, int]]:
    """Consecutive waypoint pairs (member k -> member k+1, or start -> end)."""
    w = graph.waypoints.tolist()
    return list(zip(w[:-1], w[1:], strict=True))


def _unreachable(graph: PDIGraph, a: int, b: int) -> str:
    """Reason text for an unreachable leg a -> b."""
    if b == graph.end and a == graph.start:
        return REASON_UNREACHABLE
    return f"{REASON_UNREACHABLE}: node {b} (member) unreachable from node {a}"


def _join(paths: list[list[int]]) -> tuple[int, ...]:
    """Concatenate leg paths, dropping the repeated joint nodes."""
    out: list[int] = paths[0][:1] if paths else []
    for p in paths:
        out.extend(p[1:])
    return tuple(out)


def _dijkstra_scipy(graph: PDIGraph) -> PDIResult:
    """Dijkstra with scipy.sparse.csgraph from every leg's first node (one call)."""
    from scipy.sparse.csgraph import dijkstra  # scipy loads when this backend is asked for

    legs = _legs(graph)
    srcs = np.array([a for a, _ in legs])
    dist, pred = dijkstra(graph.csr, directed=True, indices=srcs, return_predecessors=True)
    total = 0.0
    paths: list[list[int]] = []
    for k, (a, b) in enumerate(legs):
        d = float(dist[k, b])
        if not np.isfinite(d):
            return PDIResult(float("inf"), (), _unreachable(graph, a, b), "dijkstra-scipy")
        path = [b]
        while path[-1] != a:
            path.append(int(pred[k, path[-1]]))
        paths.append(path[::-1])
        total += d
    return PDIResult(total, _join(paths), "", "dijkstra-scipy")


def _heap_leg(
    indptr: list[int], indices: list[int], weights: list[float], n: int, a: int, b: int,
    base: int = 0,
) -> tuple[float, list[int]]:
    """Binary-heap Dijkstra a -> b, stopping when b is settled; (inf, []) if unreachable.
    The search stays within nodes ``base .. base + n - 1`` (one graph among several)."""
    inf = float("inf")
    dist = [inf] * n
    pred = [-1] * n
    done = [False] * n
    dist[a - base] = 0.0
    heap = [(0.0, a)]
    while heap:
        d, u = heapq.heappop(heap)
        if done[u - base]:
            continue
        done[u - base] = True
        if u == b:
            break
        for k in range(indptr[u], indptr[u + 1]):
            v = indices[k]
            nd = d + weights[k]
            if nd < dist[v - base]:
                dist[v - base] = nd
                pred[v - base] = u
                heapq.heappush(heap, (nd, v))
    if not done[b - base]:
        return inf, []
    path = [b]
    while path[-1] != a:
        path.append(pred[path[-1] - base])
    return dist[b - base], path[::-1]


def _dijkstra_heap(graph: PDIGraph) -> PDIResult:
    """Pure-Python heap Dijkstra over the CSR arrays, one early-stopping search per leg."""
    indptr = graph.indptr.tolist()
    indices = graph.edge_j.tolist()
    weights = graph.edge_w.tolist()
    total = 0.0
    paths: list[list[int]] = []
    for a, b in _legs(graph):
        d, path = _heap_leg(indptr, indices, weights, graph.n_nodes, a, b)
        if not path:
            return PDIResult(float("inf"), (), _unreachable(graph, a, b), "dijkstra-heap")
        paths.append(path)
        total += d
    return PDIResult(total, _join(paths), "", "dijkstra-heap")


def _check_graph(graph: PDIGraph) -> None:
    """ConfigError unless ``graph`` is a PDIGraph (build_pdi_graph's result)."""
    if not isinstance(graph, PDIGraph):
        raise ConfigError("graph", type(graph).__name__, "a PDIGraph from build_pdi_graph")


def pdi_dijkstra(graph: PDIGraph, backend: Literal["heap", "scipy"] = "heap") -> PDIResult:
    """PDI by Dijkstra (``backend='heap'`` pure-Python heap, ``'scipy'`` csgraph.dijkstra)."""
    if backend not in ("heap", "scipy"):
        raise ConfigError("backend", backend, "one of 'heap', 'scipy'")
    _check_graph(graph)
    if graph.waypoints.size < 2:  # one-vehicle platoon
        return PDIResult(0.0, (graph.start,), "", "dijkstra-" + backend)
    return _dijkstra_heap(graph) if backend == "heap" else _dijkstra_scipy(graph)


def pdi_milp(graph: PDIGraph, time_limit: float = 10.0) -> PDIResult:
    """PDI by the 0-1 programme Eq. 28-29 (HiGHS via scipy.optimize.milp).

    With several legs (``through_members``) the programme has one block of binary edge
    variables per leg, each with its own Eq. 29 flow constraints; a single HiGHS call solves all.
    ``time_limit`` [s] is HiGHS's limit (finite, > 0).
    """
    import scipy.sparse as sp  # scipy.optimize loads when the 0-1 programme is asked for
    from scipy.optimize import Bounds, LinearConstraint, milp

    _check_graph(graph)
    check_range("time_limit", time_limit, 0.0, None, low_open=True)
    if graph.waypoints.size < 2:
        return PDIResult(0.0, (graph.start,), "", "milp")
    n, m = graph.n_nodes, graph.n_edges
    if m == 0:
        return PDIResult(float("inf"), (), REASON_UNREACHABLE + " (no edges)", "milp")
    legs = _legs(graph)
    n_legs = len(legs)
    cols = np.arange(m)
    # incidence: +1 where edge e leaves node i, -1 where it enters
    inc = sp.csr_matrix(
        (
            np.concatenate([np.ones(m), -np.ones(m)]),
            (np.concatenate([graph.edge_i, graph.edge_j]), np.concatenate([cols, cols])),
        ),
        shape=(n, m),
    )
    a_eq = sp.block_diag([inc] * n_legs, format="csr") if n_legs > 1 else inc
    b = np.zeros((n_legs, n))
    ub = np.ones((n_legs, m))
    for k, (s, e) in enumerate(legs):
        b[k, s] = 1.0  # Eq. 29: out(start) - in(start) = 1
        b[k, e] = -1.0  # Eq. 29: in(end) - out(end) = 1
        ub[k, graph.edge_j == s] = 0.0  # Eq. 29: nothing enters the start node
        ub[k, graph.edge_i == e] = 0.0  # Eq. 29: nothing leaves the end node
    c = np.tile(graph.edge_w, n_legs)  # Eq. 28: J_path = sum ED_e u_e
    res = milp(
        c=c,
        constraints=LinearConstraint(a_eq, b.ravel(), b.ravel()),
        integrality=np.ones(c.size),
        bounds=Bounds(np.zeros(c.size), ub.ravel()),
        options={"time_limit": time_limit},
    )
    if res.status == 2:
        return PDIResult(
            float("inf"), (), REASON_UNREACHABLE + " (0-1 programme infeasible)", "milp"
        )
    if res.x is None or res.status != 0:
        return PDIResult(float("inf"), (), f"milp status {res.status}: {res.message}", "milp")
    u = res.x.reshape(n_legs, m) > 0.5
    paths: list[list[int]] = []
    for k, (s, e) in enumerate(legs):
        succ = dict(zip(graph.edge_i[u[k]].tolist(), graph.edge_j[u[k]].tolist(), strict=True))
        path = [s]
        while path[-1] != e and len(path) <= n:
            path.append(succ[path[-1]])
        paths.append(path)
    value = float(np.sum(c[res.x > 0.5]))
    return PDIResult(value, _join(paths), "", "milp")


def compute_pdi(
    platoon_x: ArrayLike,
    platoon_y: ArrayLike,
    others_x: ArrayLike | None,
    others_y: ArrayLike | None,
    lanes_count: int,
    lane_width: float = 4.0,
    params: PDIParams | None = None,
    method: Literal["dijkstra", "milp"] = "dijkstra",
) -> PDIResult:
    """Build the PDI graph for a layout and return its PDI (``method='dijkstra'`` or ``'milp'``)."""
    if method not in ("dijkstra", "milp"):
        raise ConfigError("method", method, "one of 'dijkstra', 'milp'")
    graph = build_pdi_graph(
        platoon_x, platoon_y, others_x, others_y, lanes_count, lane_width, params
    )
    return pdi_dijkstra(graph) if method == "dijkstra" else pdi_milp(graph)
