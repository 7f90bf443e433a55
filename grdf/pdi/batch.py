"""The PDI of many layouts at once: one vectorised graph build for all of them (Eq. 27).

:func:`pdi_rows` gives, for every row r of (R, n) platoon and (R, M) other-vehicle arrays,
exactly ``pdi_dijkstra(build_pdi_graph(row r)).value`` (the same doubles: every node, edge and
weight is computed by the same operations as :mod:`grdf.pdi.graph`, and the shortest legs by
the same heap Dijkstra; one difference: a member more than a lane width off the road,
which ``build_pdi_graph`` refuses, is clipped to the edge lane here, since the game's
predicted positions are not user input).  The R graphs are built as one graph of R disconnected components:

* the anchors of every row (its occupied nodes and its free window ends, in the order
  :func:`grdf.pdi.graph.build_pdi_graph` lists them) are flattened row after row and sorted by
  (row, key) with a stable sort, so each row keeps its own stable key order;
* fill nodes, same-lane and lateral edges never join two rows (gaps, neighbours and nearest
  nodes are taken within a row only; the nearest-node search runs on complex keys
  row + i key, which NumPy orders lexicographically);
* node indices are global, so the CSR order of every row's edges is the one it has alone.

This is what the coalition game's GRDF-GT formation term asks for (one layout per joint
action and coalition, :func:`grdf.game.profits.pdi_formation`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grdf.errors import ConfigError, check_int, check_range, number_array, params_or_default
from grdf.pdi.graph import _TIE, PDIParams, check_positions
from grdf.pdi.solve import _heap_leg
from grdf.sim.road import lane_index

__all__ = ["pdi_rows"]

FloatArray = NDArray[np.float64]


class _Rows(NamedTuple):
    """Every row's window (R,) and its occupied positions (R, n + M)."""

    lo: FloatArray  # [m] rear end of the window
    span: FloatArray  # [m] window length
    big: FloatArray  # [m] key stride of a lane
    x: FloatArray  # [m] (R, n + M) platoon members first, then the others
    y: FloatArray  # [m]
    lane: NDArray[np.int64]  # (R, n + M) lane index (members clipped to the road)
    valid: NDArray[np.bool_]  # (R, n + M) members, and the others inside the window on the road


class _Flat(NamedTuple):
    """Sorted anchors (then nodes) of all rows, row after row."""

    key: FloatArray  # lane * big + (x - lo) of its row
    lane: NDArray[np.int64]
    row: NDArray[np.int64]
    slot: NDArray[np.int64]  # anchors: occupied slot (< n + M) or a window end (>= n + M)


def _inputs(px: ArrayLike, py: ArrayLike, ox: ArrayLike, oy: ArrayLike, lanes_count: int,
            lane_width: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(R, n) and (R, M) float arrays, or ConfigError naming the bad field."""
    check_int("lanes_count", lanes_count, 1, 8)
    check_range("lane_width", lane_width, 0.0, None, low_open=True)
    px_, py_ = number_array("platoon_x", px), number_array("platoon_y", py)
    if px_.ndim != 2 or px_.shape[1] < 1 or py_.shape != px_.shape:
        raise ConfigError("platoon_y", py_.shape, f"(R, n >= 1), the shape of platoon_x {px_.shape}")
    ox_, oy_ = number_array("others_x", ox), number_array("others_y", oy)
    if ox_.shape != oy_.shape or ox_.ndim != 2 or ox_.shape[0] != px_.shape[0]:
        raise ConfigError("others_y", oy_.shape, f"(R, M), the shape of others_x {ox_.shape}")
    check_positions(px_, py_, ox_, oy_)
    return px_, py_, ox_, oy_


def _rows(px: FloatArray, py: FloatArray, ox: FloatArray, oy: FloatArray, lanes_count: int,
          lane_width: float, prm: PDIParams) -> _Rows:
    """Windows (graph._window) and occupied positions (graph._occupied) of every row."""
    lo = np.minimum.reduce(px, axis=1) - prm.margin
    hi = np.maximum.reduce(px, axis=1) + prm.margin
    span = hi - lo
    big = 2.0 * span + 10.0 * prm.d_n_max + 1.0
    top = lanes_count - 1
    p_lane = np.minimum(np.maximum(lane_index(py, lane_width), 0), top)
    o_lane = lane_index(oy, lane_width)
    o_ok = (ox >= lo[:, None]) & (ox <= hi[:, None]) & (o_lane >= 0) & (o_lane <= top)
    valid = np.concatenate([np.ones(px.shape, dtype=bool), o_ok], axis=1)
    return _Rows(lo, span, big, np.concatenate([px, ox], axis=1), np.concatenate([py, oy], axis=1),
                 np.concatenate([p_lane, o_lane], axis=1), valid)  # fmt: skip


def _anchors(rows: _Rows, lanes_count: int) -> _Flat:
    """Every row's anchors (graph._anchors): its occupied nodes, then the window's rear ends
    and front ends of the lanes not occupied there; sorted by (row, key), stably."""
    r_count, n_occ = rows.x.shape
    occ_x = rows.x - rows.lo[:, None]
    lanes = np.arange(lanes_count)
    in_lane = rows.valid[:, :, None] & (rows.lane[:, :, None] == lanes)  # (R, n + M, L)
    at_lo = np.logical_or.reduce(in_lane & (occ_x <= _TIE)[:, :, None], axis=1)
    at_hi = np.logical_or.reduce(in_lane & (occ_x >= (rows.span - _TIE)[:, None])[:, :, None],
                                 axis=1) | (rows.span <= _TIE)[:, None]  # fmt: skip
    ends = np.broadcast_to(lanes.astype(np.float64), (r_count, lanes_count))
    lane = np.concatenate([rows.lane.astype(np.float64), ends, ends], axis=1)
    x_rel = np.concatenate([occ_x, np.zeros((r_count, lanes_count)),
                            np.broadcast_to(rows.span[:, None], (r_count, lanes_count))], axis=1)
    valid = np.concatenate([rows.valid, ~at_lo, ~at_hi], axis=1)
    sel = valid.reshape(-1).nonzero()[0]
    key = (lane * rows.big[:, None] + x_rel).reshape(-1)[sel]
    row, slot = np.divmod(sel, lane.shape[1])
    order = np.lexsort((key, row))  # stable: ties keep the order the row lists them in
    return _Flat(key[order], lane.reshape(-1)[sel][order].astype(np.int64), row[order],
                 slot[order])  # fmt: skip


def _fill(anc: _Flat, rows: _Rows, prm: PDIParams) -> tuple[_Flat, NDArray[np.int64]]:
    """Fill rule (graph._fill) in every same-lane gap of every row: the nodes (slot -1 for
    free ones) and the node index of every anchor."""
    gaps = np.diff(anc.key)
    k = np.floor(gaps / prm.d_n_max + _TIE).astype(np.int64)
    # other lane or other row: no fill
    k[(gaps > rows.span[anc.row[:-1]] + _TIE) | (anc.row[1:] != anc.row[:-1])] = 0
    before = np.concatenate([[0], np.cumsum(k)])
    n_nodes = anc.key.size + int(before[-1])
    apos = np.arange(anc.key.size) + before
    key, lane = np.empty(n_nodes), np.empty(n_nodes, dtype=np.int64)
    row, slot = np.empty(n_nodes, dtype=np.int64), np.full(n_nodes, -1, dtype=np.int64)
    key[apos], lane[apos], row[apos], slot[apos] = anc.key, anc.lane, anc.row, anc.slot
    seg = np.repeat(np.arange(gaps.size), k)
    if seg.size:
        rank = np.arange(seg.size) - before[seg] + 1  # 1..k within each gap
        ins = apos[seg] + rank
        key[ins] = anc.key[seg] + gaps[seg] * rank / (k[seg] + 1)
        lane[ins], row[ins] = anc.lane[seg], anc.row[seg]
    return _Flat(key, lane, row, slot), apos


def _lateral(nodes: _Flat, feasible: NDArray[np.bool_], big: FloatArray
             ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """graph._lateral_edges within every row: each feasible node to its nearest feasible
    node(s) in each adjacent lane of its own row (ties kept)."""
    fid = feasible.nonzero()[0]
    m = fid.size
    if m == 0:
        return fid, fid
    fkey, flane, frow = nodes.key[fid], nodes.lane[fid], nodes.row[fid]
    src = np.concatenate([fid, fid])
    target = np.concatenate([flane + 1, flane - 1])
    qrow = np.concatenate([frow, frow])
    q = np.concatenate([fkey, fkey]) + (target - np.concatenate([flane, flane])) * big[qrow]
    # sorted by (row, key): complex keys compare lexicographically (real part = row)
    fc, qc = np.empty(m, dtype=np.complex128), np.empty(2 * m, dtype=np.complex128)
    fc.real, fc.imag, qc.real, qc.imag = frow, fkey, qrow, q
    pos = np.searchsorted(fc, qc)
    li = np.maximum(pos - 1, 0)  # candidate just below q (valid if in the row and lane)
    ri = np.minimum(pos, m - 1)  # candidate just above q
    dl = np.where((pos > 0) & (flane[li] == target) & (frow[li] == qrow), q - fkey[li], np.inf)
    dr = np.where((pos < m) & (flane[ri] == target) & (frow[ri] == qrow), fkey[ri] - q, np.inf)
    best = np.minimum(dl, dr)
    has = best < np.inf
    take_l = has & (dl <= best + _TIE)
    take_r = has & (dr <= best + _TIE)
    return (np.concatenate([src[take_l], src[take_r]]),
            np.concatenate([fid[li[take_l]], fid[ri[take_r]]]))  # fmt: skip


class _Graph(NamedTuple):
    """The R graphs as one: CSR arrays over global node indices, members' nodes per row."""

    indptr: list[int]
    heads: list[int]
    weights: list[float]
    members: NDArray[np.int64]  # (R, n) node of every member
    starts: NDArray[np.int64]  # (R + 1,) first node of every row


def _graph(rows: _Rows, n_p: int, lanes_count: int, lane_width: float, prm: PDIParams) -> _Graph:
    """Nodes (graph._nodes), edges (graph._edges) and weights (Eq. 27, graph._weights)."""
    nodes, apos = _fill(_anchors(rows, lanes_count), rows, prm)
    r_count, n_occ = rows.x.shape
    node_x = nodes.key - nodes.lane * rows.big[nodes.row] + rows.lo[nodes.row]
    occ = (nodes.slot >= 0) & (nodes.slot < n_occ)
    occ_node, occ_flat = occ.nonzero()[0], nodes.row[occ] * n_occ + nodes.slot[occ]
    node_x[occ_node] = rows.x.reshape(-1)[occ_flat]  # exact positions of occupied nodes
    node_y = np.multiply(nodes.lane, float(lane_width), dtype=np.float64)
    if not prm.snap_to_lane:
        node_y[occ_node] = rows.y.reshape(-1)[occ_flat]
    feasible = np.ones(nodes.key.size, dtype=bool)
    feasible[occ_node[nodes.slot[occ] >= n_p]] = False
    same = ((np.diff(nodes.key) < prm.d_n_max) & (nodes.row[1:] == nodes.row[:-1])).nonzero()[0]
    a_lat, b_lat = _lateral(nodes, feasible, rows.big)
    a, b = np.concatenate([same, a_lat]), np.concatenate([same + 1, b_lat])
    ok = feasible[a] & feasible[b]
    a, b = a[ok], b[ok]
    n_nodes = nodes.key.size
    key = np.concatenate([a * n_nodes + b, b * n_nodes + a])
    key.sort()
    if key.size:
        key = key[np.concatenate([[True], key[1:] != key[:-1]])]
    ei, ej = key // n_nodes, key % n_nodes
    w = np.maximum(np.hypot(node_x[ei] - node_x[ej], node_y[ei] - node_y[ej]) / prm.length_scale
                   + prm.k_l * np.abs(nodes.lane[ei] - nodes.lane[ej]), prm.min_weight)  # fmt: skip
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(ei, minlength=n_nodes), out=indptr[1:])
    members = np.empty((r_count, n_p), dtype=np.int64)
    plat = occ_node[nodes.slot[occ] < n_p]
    members[nodes.row[plat], nodes.slot[plat]] = plat
    starts = np.searchsorted(nodes.row, np.arange(r_count + 1))
    return _Graph(indptr.tolist(), ej.tolist(), w.tolist(), members, starts)


def pdi_rows(
    platoon_x: ArrayLike,
    platoon_y: ArrayLike,
    others_x: ArrayLike,
    others_y: ArrayLike,
    lanes_count: int,
    lane_width: float = 4.0,
    params: PDIParams | None = None,
) -> FloatArray:
    """(R,) PDI of every row: ``platoon_*`` (R, n) in platoon order, ``others_*`` (R, M);
    row r gives ``pdi_dijkstra(build_pdi_graph(platoon_x[r], platoon_y[r], others_x[r],
    others_y[r], lanes_count, lane_width, params)).value`` (inf when unreachable)."""
    prm = params_or_default(params, PDIParams)
    px, py, ox, oy = _inputs(platoon_x, platoon_y, others_x, others_y, lanes_count, lane_width)
    n_p = px.shape[1]
    out = np.zeros(px.shape[0])
    if n_p < 2 or px.shape[0] == 0:  # a one-vehicle platoon: PDI 0
        return out
    g = _graph(_rows(px, py, ox, oy, lanes_count, lane_width, prm), n_p, lanes_count,
               lane_width, prm)  # fmt: skip
    starts = g.starts.tolist()
    for r, way in enumerate(g.members.tolist()):
        if not prm.through_members:
            way = [way[0], way[-1]]
        base, size = starts[r], starts[r + 1] - starts[r]
        total = 0.0
        for a, b in zip(way[:-1], way[1:], strict=True):
            d, path = _heap_leg(g.indptr, g.heads, g.weights, size, a, b, base)
            if not path:
                total = float("inf")
                break
            total += d
        out[r] = total
    return out
