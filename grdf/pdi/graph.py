"""Road node graph of the Platoon Disposition Index (PDI), Section V "PDI", Eq. 27.

Nodes (over the platoon's stretch of road ``[x_last - margin, x_leader + margin]``, all lanes):

* every platoon vehicle occupies a node at its reference point (rear-axle centre);
* every other vehicle / obstacle occupies a node at the position the caller gives (rear axle
  for vehicles, body centre for obstacles); these nodes are **infeasible**;
* free nodes fill each lane.  Fill rule: in each lane the anchors are the occupied nodes plus
  the two window ends (free nodes themselves, unless an occupied node already sits there);
  between two consecutive anchors ``g`` metres apart, ``floor(g / d_n_max)`` evenly spaced free
  nodes are inserted - the fewest that make every spacing ``< d_n_max``; the spacing is then
  ``>= d_n_max / 2 >= d_n_min`` (enforced by PDIParams) whenever ``g >= d_n_max``; shorter
  gaps (e.g. between two close vehicles) are left as they are.

Node y is the lane centre (``snap_to_lane=True``, default: the map is a lane grid, so lateral
jitter inside a lane does not change the PDI) or the vehicle's y.

Edges (directed both ways, weight ED = d_ij / D + k_l |L_i - L_j|, Eq. 27):

* same lane: lane-consecutive nodes (consecutive in x among *all* nodes of the lane, so an
  infeasible node cannot be jumped over) with ``|dx| < d_n_max``;
* adjacent lanes: each feasible node to its nearest feasible node(s) (ties kept) in each
  adjacent lane, by ``|dx|`` (the paper's "no n_k closer").

Edges touching an infeasible node are dropped.  Start = leader's node, end = last member's.

Waypoints: the paper's PDI is the shortest path start -> end.  Read literally, a *middle*
member that moved to another lane costs nothing (a free node fills its old spot), whereas SPEC
expects "a member in another lane costs about 2 k_l".  With ``through_members=True`` (default)
the path must visit every member's node in platoon order (PDI = sum of the legs member k ->
member k+1), which gives SPEC's behaviour and equals the paper's path whenever the members
already lie on its shortest path (a line platoon: 4 cars 10 m apart 3.0; an intruder between
the first two of 3 members: 22.2981).  It differs when that path can pass members by: a rear
member in the next lane (3 cars: 12.4 vs literal 12.1403), a rear pair there (4 cars: 14.1403
vs 13.1403), an intruder between the first two of 4 members (23.2981 vs 23.2216); values by
hand in tests/pdi/test_pdi.py.  ``through_members=False`` is the paper-literal start -> end path.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grdf.errors import (
    ConfigError,
    check_bool_fields,
    check_finite,
    check_int,
    check_range,
    number_array,
    params_or_default,
)
from grdf.sim.road import lane_index

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["NODE_FREE", "NODE_OTHER", "NODE_PLATOON", "PDIGraph", "PDIParams", "build_pdi_graph",
           "check_positions"]

NODE_FREE = 0  # free road node
NODE_PLATOON = 1  # occupied by a platoon vehicle (feasible)
NODE_OTHER = 2  # occupied by a background vehicle or obstacle (infeasible)

_TIE = 1e-9  # [m] tolerance for ties in nearest-node search and anchor merging


@dataclass(frozen=True)
class PDIParams:
    """Parameters of the PDI node graph and edge weight (Eq. 27)."""

    d_n_min: float = 10.0  # [m] smallest node spacing d_n^min (paper: 10 m)
    d_n_max: float = 20.0  # [m] largest node spacing / same-lane edge limit d_n^max (paper: 20 m)
    k_l: float = 10.0  # [-] lane-change weight in Eq. 27 (paper: 10)
    length_scale: float = 10.0  # [m] D in Eq. 27; d_target = 10 m (SPEC)
    margin: float = 10.0  # [m] road beyond the leader / last member included in the graph
    snap_to_lane: bool = True  # node y at the lane centre (True) or at the vehicle's y
    min_weight: float = 1e-12  # [-] floor on ED so coincident nodes keep a (tiny) positive cost
    through_members: bool = True  # path visits all members in order (SPEC); False: paper-literal

    def __post_init__(self) -> None:
        check_bool_fields(self)
        check_range("d_n_min", self.d_n_min, 0.0, None, low_open=True)
        # the fill rule guarantees spacing >= d_n_max / 2, so d_n_min must not exceed it
        check_range("d_n_max", self.d_n_max, 2.0 * self.d_n_min, None)
        check_range("k_l", self.k_l, 0.0, None)
        check_range("length_scale", self.length_scale, 0.0, None, low_open=True)
        check_range("margin", self.margin, 0.0, None)
        check_range("min_weight", self.min_weight, 0.0, 1e-6, low_open=True)


@dataclass(frozen=True, eq=False)
class PDIGraph:
    """Node graph as arrays: nodes, directed edge list (both directions, CSR order) and CSR matrix.

    Nodes are numbered in (lane, x) order; ``platoon_nodes[v]`` is the node of platoon vehicle v
    and ``node_vehicle`` maps back (platoon index for platoon nodes, index into ``others_*`` for
    infeasible nodes, -1 for free nodes).
    """

    node_x: NDArray[np.float64]  # (N,) [m]
    node_y: NDArray[np.float64]  # (N,) [m]
    node_lane: NDArray[np.int64]  # (N,) lane index
    node_kind: NDArray[np.int8]  # (N,) NODE_FREE / NODE_PLATOON / NODE_OTHER
    node_vehicle: NDArray[np.int64]  # (N,) platoon or other index, -1 for free nodes
    edge_i: NDArray[np.int64]  # (E,) tail, sorted (edges in CSR order)
    edge_j: NDArray[np.int64]  # (E,) head
    edge_w: NDArray[np.float64]  # (E,) ED weight, Eq. 27
    indptr: NDArray[np.int64]  # (N+1,) CSR row pointers into the edge arrays
    start: int  # leader's node
    end: int  # last member's node
    platoon_nodes: NDArray[np.int64]  # (n,) node of every platoon vehicle
    waypoints: NDArray[np.int64]  # nodes the path visits in order (start ... end)
    lanes_count: int
    lane_width: float

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.node_x.shape[0])

    @property
    def n_edges(self) -> int:
        """Number of directed edges."""
        return int(self.edge_i.shape[0])

    @property
    def feasible(self) -> NDArray[np.bool_]:
        """(N,) True for nodes a path may use (free and platoon nodes)."""
        return self.node_kind != NODE_OTHER

    @cached_property
    def csr(self) -> sp.csr_array:
        """(N, N) scipy.sparse CSR weights, ``csr[i, j]`` = ED of edge i -> j (built on first use)."""
        import scipy.sparse as sp  # loaded by the first graph that needs its matrix

        n = self.n_nodes
        return sp.csr_array((self.edge_w, self.edge_j, self.indptr), shape=(n, n))


def _as_vec(name: str, value: ArrayLike | None) -> NDArray[np.float64]:
    """1-D float array (empty for None), or ConfigError naming ``name``."""
    return np.zeros(0) if value is None else number_array(name, value).reshape(-1)


def _lateral_edges(
    skey: NDArray[np.float64],
    slane: NDArray[np.int64],
    feasible: NDArray[np.bool_],
    big: float,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Each feasible node -> its nearest feasible node(s) in each adjacent lane (ties kept).

    Nodes are given in sorted order of ``skey = lane * big + x``.
    """
    fid = feasible.nonzero()[0]
    m = fid.size
    if m == 0:
        return fid, fid
    fkey, flane = skey[fid], slane[fid]
    src = np.concatenate([fid, fid])
    target = np.concatenate([flane + 1, flane - 1])
    shift = (target - np.concatenate([flane, flane])) * big
    q = np.concatenate([fkey, fkey]) + shift  # the source's x, in the target lane's key range
    pos = np.searchsorted(fkey, q)
    li = np.maximum(pos - 1, 0)  # candidate just below q (valid if pos > 0)
    ri = np.minimum(pos, m - 1)  # candidate just above q (valid if pos < m)
    dl = np.where((pos > 0) & (flane[li] == target), q - fkey[li], np.inf)
    dr = np.where((pos < m) & (flane[ri] == target), fkey[ri] - q, np.inf)
    best = np.minimum(dl, dr)
    has = best < np.inf
    take_l = has & (dl <= best + _TIE)
    take_r = has & (dr <= best + _TIE)
    a = np.concatenate([src[take_l], src[take_r]])
    b = np.concatenate([fid[li[take_l]], fid[ri[take_r]]])
    return a, b


class _Window(NamedTuple):
    """The platoon's stretch of road and the lane stride of the node sort key."""

    lo: float  # [m] x of the window's rear end
    hi: float  # [m] x of its front end
    span: float  # [m] window length hi - lo
    big: float  # [m] sort key = lane * big + (x - lo)


class _Occupied(NamedTuple):
    """Occupied nodes: the platoon vehicles, then the other vehicles inside the window."""

    x: NDArray[np.float64]  # [m] (n_p + n_o,) exact positions
    y: NDArray[np.float64]  # [m] (n_p + n_o,)
    lane: NDArray[np.float64]  # (n_p + n_o,) lane index (as float, for the sort key)
    others: NDArray[np.int64]  # (n_o,) index into others_* of each other occupied node
    n_p: int  # platoon vehicles


class _Nodes(NamedTuple):
    """Nodes in (lane, x) order."""

    key: NDArray[np.float64]  # (N,) sort key lane * big + (x - lo)
    x: NDArray[np.float64]  # [m] (N,)
    y: NDArray[np.float64]  # [m] (N,)
    lane: NDArray[np.int64]  # (N,)
    kind: NDArray[np.int8]  # (N,) NODE_FREE / NODE_PLATOON / NODE_OTHER
    vehicle: NDArray[np.int64]  # (N,) platoon or other index, -1 for free nodes
    occupied: NDArray[np.int64]  # (n_p + n_o,) node of every occupied position


def _checked_inputs(
    platoon_x: ArrayLike, platoon_y: ArrayLike, others_x: ArrayLike | None,
    others_y: ArrayLike | None, lanes_count: int, lane_width: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(px, py, ox, oy) as float vectors, or ConfigError naming the bad field."""  # fmt: skip
    check_int("lanes_count", lanes_count, 1, 8)
    check_range("lane_width", lane_width, 0.0, None, low_open=True)
    px, py = _as_vec("platoon_x", platoon_x), _as_vec("platoon_y", platoon_y)
    if px.size < 1 or py.shape != px.shape:
        raise ConfigError("platoon_y", py.shape, f"non-empty, same shape as platoon_x {px.shape}")
    ox, oy = _as_vec("others_x", others_x), _as_vec("others_y", others_y)
    if oy.shape != ox.shape:
        raise ConfigError("others_y", oy.shape, f"same shape as others_x {ox.shape}")
    check_positions(px, py, ox, oy)
    check_members_on_road(py, lanes_count, lane_width)
    return px, py, ox, oy


def check_members_on_road(py: NDArray[np.float64], lanes_count: int, lane_width: float) -> None:
    """ConfigError unless every member's y lies on the road or within one lane width beyond
    its edge lanes' centres, y in [-lane_width, lanes_count * lane_width] (lane k's centre at
    k * lane_width); such a y is then clipped to the nearest lane of the road."""
    lo, hi = -lane_width, lanes_count * lane_width
    off = np.flatnonzero((py < lo) | (py > hi))
    if off.size:
        k = int(off[0])
        raise ConfigError(f"platoon_y[{k}]", float(py[k]),
                          f"on the road or one lane beside it, in [{lo:g}, {hi:g}] m for "
                          f"{lanes_count} lanes of {lane_width:g} m")


def check_positions(px: NDArray[np.float64], py: NDArray[np.float64], ox: NDArray[np.float64],
                    oy: NDArray[np.float64]) -> None:
    """ConfigError naming the first bad position array: the platoon's must be finite; an other
    vehicle's x may be +-inf (outside every window, so not in the graph) but not NaN, and its
    y must be finite (it picks the lane)."""
    check_finite(("platoon_x", px), ("platoon_y", py), allowed="finite positions [m]")
    if np.isnan(ox).any():
        raise ConfigError("others_x", "NaN", "numbers [m] (+-inf: a vehicle outside the window)")
    check_finite(("others_y", oy), allowed="finite positions [m]")


def _window(px: NDArray[np.float64], prm: PDIParams) -> _Window:
    """[x_last - margin, x_leader + margin] and the key stride: keys of different lanes
    differ by more than span + 10 d_n_max, same-lane keys by at most span."""
    lo = float(px.min()) - prm.margin
    hi = float(px.max()) + prm.margin
    span = hi - lo
    return _Window(lo, hi, span, 2.0 * span + 10.0 * prm.d_n_max + 1.0)


def _occupied(
    px: NDArray[np.float64], py: NDArray[np.float64], ox: NDArray[np.float64],
    oy: NDArray[np.float64], lanes_count: int, lane_width: float, win: _Window,
) -> _Occupied:
    """Platoon vehicles (lanes clipped to the road) and the others inside the window and
    on the road (nearest lane centre)."""  # fmt: skip
    top = lanes_count - 1
    p_lane = np.minimum(np.maximum(lane_index(py, lane_width), 0), top)
    o_lane_f = lane_index(oy, lane_width)
    o_idx = ((ox >= win.lo) & (ox <= win.hi) & (o_lane_f >= 0) & (o_lane_f <= top)).nonzero()[0]
    return _Occupied(np.concatenate([px, ox[o_idx]]), np.concatenate([py, oy[o_idx]]),
                     np.concatenate([p_lane, o_lane_f[o_idx]]), o_idx, px.size)  # fmt: skip


def _anchors(
    occ: _Occupied, lanes_count: int, win: _Window
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
    """Anchors (occupied nodes + the window ends of every lane, unless occupied there) sorted
    by key: (key, lane, index of each sorted anchor; < n_occ: that occupied node)."""
    occ_x = occ.x - win.lo
    lanes = np.arange(lanes_count, dtype=np.float64)
    at_lo = np.zeros(lanes_count, dtype=bool)
    at_hi = np.zeros(lanes_count, dtype=bool) if win.span > _TIE else np.ones(lanes_count, bool)
    at_lo[occ.lane[occ_x <= _TIE].astype(np.int64)] = True
    at_hi[occ.lane[occ_x >= win.span - _TIE].astype(np.int64)] = True
    end_lane = np.concatenate([lanes[~at_lo], lanes[~at_hi]])
    end_x = np.concatenate([np.zeros(lanes_count)[~at_lo],
                            np.full(lanes_count, win.span)[~at_hi]])  # fmt: skip
    alane = np.concatenate([occ.lane, end_lane])
    akey = alane * win.big + np.concatenate([occ_x, end_x])
    aorder = np.argsort(akey, kind="stable")
    return akey[aorder], alane[aorder].astype(np.int64), aorder


def _fill(
    akey: NDArray[np.float64], alane: NDArray[np.int64], win: _Window, prm: PDIParams
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
    """Fill rule: floor(gap / d_n_max) evenly spaced free nodes in every same-lane gap
    between anchors.  Returns (node keys, node lanes, node index of each anchor)."""
    gaps = np.diff(akey)
    k = np.floor(gaps / prm.d_n_max + _TIE).astype(np.int64)
    k[gaps > win.span + _TIE] = 0  # consecutive anchors in different lanes
    before = np.concatenate([[0], np.cumsum(k)])  # free nodes inserted before anchor s
    n_nodes = akey.size + int(before[-1])
    apos = np.arange(akey.size) + before  # anchor s -> its node index in sorted order
    skey = np.empty(n_nodes)
    skey[apos] = akey
    node_lane = np.empty(n_nodes, dtype=np.int64)
    node_lane[apos] = alane
    seg = np.repeat(np.arange(gaps.size), k)
    if seg.size:
        rank = np.arange(seg.size) - before[seg] + 1  # 1..k within each gap
        ins = apos[seg] + rank
        skey[ins] = akey[seg] + gaps[seg] * rank / (k[seg] + 1)
        node_lane[ins] = alane[seg]
    return skey, node_lane, apos


def _nodes(
    occ: _Occupied, lanes_count: int, lane_width: float, win: _Window, prm: PDIParams
) -> _Nodes:
    """All nodes: the anchors, the free nodes between them, their kinds and positions."""
    akey, alane, aorder = _anchors(occ, lanes_count, win)
    skey, node_lane, apos = _fill(akey, alane, win, prm)
    n_nodes, n_occ, n_p = skey.size, occ.x.size, occ.n_p
    node_x = skey - node_lane * win.big + win.lo
    # nodes are in (lane, x) order; anchor aorder[s] (< n_occ: an occupied node) sits at apos[s]
    occ_node = np.empty(n_occ, dtype=np.int64)
    is_occ = aorder < n_occ
    occ_node[aorder[is_occ]] = apos[is_occ]
    node_kind = np.zeros(n_nodes, dtype=np.int8)
    node_kind[occ_node[:n_p]] = NODE_PLATOON
    node_kind[occ_node[n_p:]] = NODE_OTHER
    node_vehicle = np.full(n_nodes, -1, dtype=np.int64)
    node_vehicle[occ_node[:n_p]] = np.arange(n_p)
    node_vehicle[occ_node[n_p:]] = occ.others
    node_x[occ_node] = occ.x  # exact positions of occupied nodes
    node_y = np.multiply(node_lane, float(lane_width), dtype=np.float64)
    if not prm.snap_to_lane:
        node_y[occ_node] = occ.y
    return _Nodes(skey, node_x, node_y, node_lane, node_kind, node_vehicle, occ_node)


def _edges(
    nodes: _Nodes, win: _Window, prm: PDIParams
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Directed edges (tail, head) in CSR order, both directions, none touching an
    infeasible node: lane-consecutive nodes closer than d_n_max, and each feasible node
    to its nearest feasible node(s) in the adjacent lanes."""
    feasible = nodes.kind != NODE_OTHER
    n_nodes = nodes.key.size
    # same lane: consecutive among all nodes of the lane (no jumping over an infeasible node)
    same = (np.diff(nodes.key) < prm.d_n_max).nonzero()[0]  # other lanes: >= 10 d_n_max apart
    a_lat, b_lat = _lateral_edges(nodes.key, nodes.lane, feasible, win.big)
    a = np.concatenate([same, a_lat])
    b = np.concatenate([same + 1, b_lat])
    ok = feasible[a] & feasible[b]
    a, b = a[ok], b[ok]
    # both directions, deduplicated (lateral pairs may be found from both ends), CSR order
    key = np.concatenate([a * n_nodes + b, b * n_nodes + a])
    key.sort()
    if key.size:
        key = key[np.concatenate([[True], key[1:] != key[:-1]])]
    return key // n_nodes, key % n_nodes


def _weights(
    nodes: _Nodes, ei: NDArray[np.int64], ej: NDArray[np.int64], prm: PDIParams
) -> NDArray[np.float64]:
    """Eq. 27: ED = d / D + k_l |L_i - L_j| (floored at min_weight)."""
    d = np.hypot(nodes.x[ei] - nodes.x[ej], nodes.y[ei] - nodes.y[ej])
    return np.maximum(
        d / prm.length_scale + prm.k_l * np.abs(nodes.lane[ei] - nodes.lane[ej]), prm.min_weight
    )


def build_pdi_graph(
    platoon_x: ArrayLike,
    platoon_y: ArrayLike,
    others_x: ArrayLike | None,
    others_y: ArrayLike | None,
    lanes_count: int,
    lane_width: float = 4.0,
    params: PDIParams | None = None,
) -> PDIGraph:
    """Build the PDI node graph; platoon arrays in platoon order (index 0 = leader).

    ``others_*`` are node positions of background vehicles (rear axle) and obstacles (centre);
    those outside the window or off the road are ignored.  Platoon members must be on the road
    or at most one lane beside it (ConfigError otherwise); their lanes are clipped to the road.
    """
    prm = params_or_default(params, PDIParams)
    px, py, ox, oy = _checked_inputs(platoon_x, platoon_y, others_x, others_y, lanes_count,
                                     lane_width)  # fmt: skip
    win = _window(px, prm)
    nodes = _nodes(_occupied(px, py, ox, oy, lanes_count, lane_width, win), lanes_count,
                   lane_width, win, prm)  # fmt: skip
    ei, ej = _edges(nodes, win, prm)
    n_nodes, n_p = nodes.key.size, px.size
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(ei, minlength=n_nodes), out=indptr[1:])
    members = nodes.occupied[:n_p]
    return PDIGraph(
        node_x=nodes.x,
        node_y=nodes.y,
        node_lane=nodes.lane,
        node_kind=nodes.kind,
        node_vehicle=nodes.vehicle,
        edge_i=ei,
        edge_j=ej,
        edge_w=_weights(nodes, ei, ej, prm),
        indptr=indptr,
        start=int(members[0]),
        end=int(members[-1]),
        platoon_nodes=members,
        waypoints=members if prm.through_members else members[[0, -1]][: 1 + (n_p > 1)],
        lanes_count=int(lanes_count),
        lane_width=float(lane_width),
    )
