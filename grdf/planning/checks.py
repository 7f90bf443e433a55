"""The dynamic stability checker and the collision check of the lattice planner."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grdf import libm
from grdf.planning.prediction import Boxes, half_extents
from grdf.planning.types import FrenetState, LatticeParams, Surroundings
from grdf.sim.road import lane_index


def dynamics_ok(
    lon_v: np.ndarray, lon_a: np.ndarray, lon_j: np.ndarray, p: LatticeParams
) -> np.ndarray:
    """Longitudinal part of the stability checker: speed, accel, jerk limits, (M,)."""
    tol = p.tolerance
    ok = (lon_v >= -tol) & (lon_v <= p.max_speed + tol)
    ok &= (lon_a <= p.max_accel + tol) & (lon_a >= -p.max_decel - tol)
    ok &= np.abs(lon_j) <= p.max_jerk + tol
    return np.asarray(ok.all(axis=1))


def lateral_dynamics_ok(
    s_d: np.ndarray, s_dd: np.ndarray, d_d: np.ndarray, d_dd: np.ndarray, p: LatticeParams
) -> np.ndarray:
    """Combined part of the checker: curvature, lateral accel and heading, (C,)."""
    v = np.maximum(np.sqrt(s_d * s_d + d_d * d_d), p.speed_floor)
    cross = s_d * d_dd - d_d * s_dd
    kappa = cross / (v * v * v)  # exact curvature of the Cartesian path (straight road)
    a_lat = cross / v  # = v^2 kappa, centripetal acceleration
    heading_ok = np.abs(d_d) <= libm.tan(p.max_heading) * np.maximum(s_d, p.speed_floor)
    ok = (np.abs(kappa) <= p.max_curvature + p.tolerance) & heading_ok
    ok &= np.abs(a_lat) <= p.max_lat_accel + p.tolerance
    return np.asarray(ok.all(axis=1))




def starts_behind(state: FrenetState, others: Surroundings, p: LatticeParams) -> np.ndarray:
    """(N,) bool: the vehicle's front bumper is behind the ego's rear bumper now.

    Such a vehicle is the ego's obstacle only at samples where the ego's body leaves
    its current lane (see :func:`check_collisions`): coming into the ego's lane behind
    it (a faster car merging in or catching up), keeping clear is its job, as it is a
    follower's; the ego changing lanes in front of it must not cut it off.
    """
    front_o = np.asarray(others.x) - p.rear_overhang + np.asarray(others.length)
    return np.asarray(front_o < state.s - p.rear_overhang)


def ego_extents(
    s: np.ndarray,
    d: np.ndarray,
    s_d: np.ndarray,
    d_d: np.ndarray,
    p: LatticeParams,
    aligned: bool | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x_lo, x_hi, y_lo, y_hi), each (C, K), of the ego's axis-aligned box on its paths.

    Heading from the path tangent, speed floored as in the checker (standstill: ~0).
    ``aligned`` (default: no path has lateral motion) takes the boxes as aligned with
    the road; either way is exact for a path without lateral motion, but they differ
    in the last bit, so a batch of plans (grdf.planning.batch) picks per plan as here.
    """
    if aligned is None:
        aligned = not d_d.any()
    if aligned:  # all paths aligned with the road (no lateral motion)
        x_lo = s - p.rear_overhang
        return x_lo, x_lo + p.ego_length, d - 0.5 * p.ego_width, d + 0.5 * p.ego_width
    s_f = np.maximum(s_d, p.speed_floor)
    hyp = np.sqrt(s_f * s_f + d_d * d_d)  # (np.hypot is several times slower)
    ce, se = s_f / hyp, d_d / hyp
    off = 0.5 * p.ego_length - p.rear_overhang  # rear axle -> body centre
    hx, hy = half_extents(p.ego_length, p.ego_width, ce, se)
    cx, cy = s + off * ce, d + off * se
    return cx - hx, cx + hx, cy - hy, cy + hy


class _Pairs(NamedTuple):
    """(sample, vehicle) pairs to check, sorted by sample, with the vehicles' box extents."""

    k: np.ndarray  # (P,) sample index
    n: np.ndarray  # (P,) vehicle index
    x_lo: np.ndarray  # [m] (P,) box extents
    x_hi: np.ndarray
    y_lo: np.ndarray
    y_hi: np.ndarray
    behind: np.ndarray  # indices of the pairs whose vehicle starts behind the ego
    k_behind: np.ndarray  # their samples
    exempt: np.ndarray | None  # (P,) bool, the vehicle is the decision's reference, or None
    first: np.ndarray  # indices of the pairs at sample 0
    last: np.ndarray  # indices of the pairs at the last sample
    v_last: np.ndarray | None  # [m/s] predicted speeds of the vehicles of ``last``
    starts: np.ndarray  # index of the first pair of each sample present
    k_starts: np.ndarray  # those samples
    n_veh: int  # [-] N


def make_pairs(
    boxes: Boxes,
    k: np.ndarray,
    n: np.ndarray,
    behind: np.ndarray | None,
    exempt: np.ndarray | None,
) -> _Pairs:
    """The pairs (k, n) with the vehicles' box extents and flags gathered."""
    flat = k * boxes.cx.shape[1] + n
    cx, cy = boxes.cx.ravel().take(flat), boxes.cy.ravel().take(flat)
    hx = boxes.hx.ravel().take(flat) if boxes.hx.ndim == 2 else boxes.hx.take(n)
    hy = boxes.hy.ravel().take(flat) if boxes.hy.ndim == 2 else boxes.hy.take(n)
    last = (k == boxes.cx.shape[0] - 1).nonzero()[0]
    bh = np.zeros(0, dtype=int) if behind is None else behind[n].nonzero()[0]
    ex = None if exempt is None or not exempt[n].any() else exempt[n]
    new_k = np.ones(k.size, dtype=bool)  # k is sorted: first pair of each sample
    np.not_equal(k[1:], k[:-1], out=new_k[1:])
    starts = new_k.nonzero()[0]
    return _Pairs(
        k, n, cx - hx, cx + hx, cy - hy, cy + hy, bh, k[bh], ex, (k == 0).nonzero()[0], last,
        None if boxes.v_end is None else boxes.v_end[n[last]], starts, k[starts],
        boxes.cx.shape[1],
    )  # fmt: skip


def make_pairs_stacked(
    cat: Boxes, k: np.ndarray, col: np.ndarray, counts: np.ndarray, n_veh: np.ndarray,
    behind: np.ndarray, exempt: np.ndarray | None, has_exempt: np.ndarray,
) -> list[_Pairs]:
    """:func:`make_pairs` of several groups at once (each its vehicles' boxes against its
    own pairs): the vehicles are the columns of ``cat`` (half extents (K, N)), ``n_veh``
    (G,) of each group in turn; the pairs (k, col) come group by group, ``counts`` (G,) of each
    (:func:`grdf.planning.prediction.near_pairs_stacked`).  ``behind`` (N,) and ``exempt``
    (N,) (or None) flag the vehicles; ``has_exempt`` (G,) says whose group passes
    exempt flags (:func:`make_pairs`' ``exempt`` not None)."""
    n_k, n_all = cat.cx.shape
    flat = k * n_all + col
    cx, cy = cat.cx.ravel().take(flat), cat.cy.ravel().take(flat)
    hx, hy = cat.hx.ravel().take(flat), cat.hy.ravel().take(flat)
    x_lo, x_hi, y_lo, y_hi = cx - hx, cx + hx, cy - hy, cy + hy
    lo = np.concatenate([[0], np.cumsum(counts)]).astype(int)
    first = np.concatenate([[0], np.cumsum(n_veh)[:-1]]).astype(int)
    grp = np.repeat(np.arange(counts.size), counts)
    n = col - first[grp]
    new_k = np.ones(k.size, dtype=bool)  # first pair of each sample of each group
    np.not_equal(k[1:], k[:-1], out=new_k[1:])
    new_k[lo[:-1][counts > 0]] = True
    idx = [(k == n_k - 1).nonzero()[0], behind[col].nonzero()[0], (k == 0).nonzero()[0],
           new_k.nonzero()[0]]  # last, behind, first, starts  # fmt: skip
    cuts = [np.searchsorted(i, lo).tolist() for i in idx]
    rel = [i - lo[grp[i]] for i in idx]
    k_of = [k[i] for i in idx]
    v_last = None if cat.v_end is None else cat.v_end[col[idx[0]]]
    ex = None if exempt is None else exempt[col]
    ex_any = np.zeros(counts.size, dtype=bool)
    if ex is not None:
        ex_any[grp[ex]] = True
    out = []
    for g in range(counts.size):
        a, b = lo[g], lo[g + 1]
        (l0, l1), (b0, b1), (f0, f1), (s0, s1) = ((c[g], c[g + 1]) for c in cuts)
        out.append(_Pairs(
            k[a:b], n[a:b], x_lo[a:b], x_hi[a:b], y_lo[a:b], y_hi[a:b], rel[1][b0:b1],
            k_of[1][b0:b1], ex[a:b] if ex is not None and has_exempt[g] and ex_any[g] else None,
            rel[2][f0:f1], rel[0][l0:l1], None if v_last is None else v_last[l0:l1],
            rel[3][s0:s1], k_of[3][s0:s1], int(n_veh[g]),
        ))  # fmt: skip
    return out


def ego_in_lane(d: np.ndarray, p: LatticeParams) -> np.ndarray:
    """(C, K) bool: the ego's body is inside its current lane (that of d[:, 0])."""
    centre = float(lane_index(d[0, 0], p.lane_width)) * p.lane_width
    return np.asarray(np.abs(d - centre) <= 0.5 * (p.lane_width - p.ego_width) + p.tolerance)


def collision_terms(
    ext: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    s_d: np.ndarray,
    in_lane: np.ndarray | None,
    pr: _Pairs,
    p: LatticeParams,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Collision flag, safety cost and headway cost (C,) of ego boxes ``ext`` (C, K).

    ``in_lane`` (C, K) is needed when vehicles that start behind the ego are among the
    pairs: they count only where the ego is outside its lane.
    """
    ex_lo, ex_hi, ey_lo, ey_hi = ext
    n_c, n_k = s_d.shape
    k = pr.k
    if n_c == 0 or k.size == 0:
        return np.zeros(n_c, dtype=bool), np.zeros(n_c), np.zeros(n_c)
    # (C, P) work arrays, updated in place (they are large: allocation dominates otherwise)
    # bumper-to-bumper gap along the road: front = the other ahead, rear = it behind
    front = ex_hi[:, k]
    np.subtract(pr.x_lo, front, out=front)
    rear = ex_lo[:, k]
    np.subtract(rear, pr.x_hi, out=rear)
    ahead = front > rear  # the other's centre is ahead of the ego's
    gap = np.maximum(front, rear, out=front)
    lat = ey_hi[:, k]
    np.subtract(pr.y_lo, lat, out=lat)
    lat2 = ey_lo[:, k]
    np.subtract(lat2, pr.y_hi, out=lat2)
    far = np.maximum(lat, lat2, out=lat) >= p.margin_lat  # laterally clear
    if in_lane is not None and pr.behind.size:
        far[:, pr.behind] |= in_lane[:, pr.k_behind]
    np.copyto(gap, np.inf, where=far)
    # a vehicle already closer than the margin now (e.g. one stuck across the lane line
    # ahead of a stopped ego) must not come any closer -- than a crawling ego cannot help:
    # even its quickest stop covers < v0 (dt + v0 / max_decel) -- but staying as close is
    # no collision.  Not so when the boxes overlap already: the (conservative) boxes then
    # cannot tell which way is out, so any candidate counts as colliding (stop)
    v0 = max(float(s_d[0, 0]), 0.0)
    creep = v0 * (p.dt + v0 / p.max_decel) if v0 <= p.speed_floor else 0.0
    near0 = np.full(pr.n_veh, np.inf)  # [m] gap now
    near0[pr.n[pr.first]] = gap[:, pr.first].min(axis=0)
    close = (near0 >= 0.0) & (near0 < p.margin_lon)
    thr = np.where(close, near0 - creep - p.tolerance, p.margin_lon)
    collide = (gap < thr[pr.n]).any(axis=1)
    # vehicles ahead in the ego's corridor
    np.copyto(gap, np.inf, where=~ahead)
    risk = 1.0 / (np.maximum(gap.min(axis=1), 0.0) + 1.0)
    if pr.v_last is not None and pr.last.size:
        collide |= _terminal_unsafe(gap, s_d, near0, creep, pr.v_last, pr, p)
    headway = _headway_cost(gap, s_d, pr, p) if p.w_headway > 0.0 else np.zeros(n_c)
    return collide, risk, headway


def _terminal_unsafe(gap: np.ndarray, s_d: np.ndarray, near0: np.ndarray, creep: float,
                     v_last: np.ndarray, pr: _Pairs, p: LatticeParams) -> np.ndarray:
    """(C,) candidates whose horizon ends in an inevitable collision (``gap`` (C, P): the
    bumper gaps to the vehicles ahead in the corridor, inf elsewhere; ``v_last``: the
    speeds of the pairs ``pr.last`` at the last sample; ``near0`` (vehicles,) the gaps now,
    ``creep`` [m] what a crawling ego covers when it stops)."""
    # terminal safety (the horizon must not end in an inevitable collision): at the last
    # sample the ego must be able to brake (max_decel) behind every vehicle ahead in its
    # corridor braking as hard, to its standstill gap -- or, if it is closer than that
    # now, to no closer than now (as above; a stopped ego may stay, a crawling one may
    # stop but not close in):
    # bumper gap >= min(max(margin_lon, obstacle_gap), gap now)
    #               + (v_e^2 - v_o^2) / (2 max_decel)
    ve = np.maximum(s_d[:, -1:], 0.0)
    brake = np.maximum(ve * ve - v_last**2, 0.0) / (2.0 * p.max_decel)
    standstill = max(p.margin_lon, p.obstacle_gap)
    now = near0[pr.n[pr.last]]
    static = np.where((now >= 0.0) & (now < standstill), now - creep, standstill)
    return (gap[:, pr.last] < static + brake - p.tolerance).any(axis=1)


def _headway_cost(gap: np.ndarray, s_d: np.ndarray, pr: _Pairs, p: LatticeParams) -> np.ndarray:
    """(C,) mean squared shortfall of the gap to the nearest vehicle ahead in the corridor
    below obstacle_gap + obstacle_time_gap v."""
    # nearest vehicle ahead in the corridor per sample (segment minima over the pairs)
    g = np.minimum.reduceat(gap, pr.starts, axis=1)  # (C, K')
    if pr.exempt is not None:
        g_other = np.minimum.reduceat(np.where(pr.exempt, np.inf, gap), pr.starts, axis=1)
        g = np.where(g < g_other, np.inf, g_other)  # nearest is the reference: no cost
    want = p.obstacle_gap + p.obstacle_time_gap * np.maximum(s_d[:, pr.k_starts], 0.0)
    short = np.maximum(want - g, 0.0)
    return np.einsum("ck,ck->c", short, short) / s_d.shape[1]


def check_collisions(
    s: np.ndarray,
    d: np.ndarray,
    s_d: np.ndarray,
    d_d: np.ndarray,
    boxes: Boxes,
    p: LatticeParams,
    behind: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Collision flag (C,) and safety cost (C,) of ego paths (C, K) against predicted boxes.

    A candidate collides when a box, inflated by the margins, overlaps the ego's at any
    sample or when its end state is unsafe (terminal check: at the last sample, for
    every vehicle ahead in the corridor, bumper gap >= max(margin_lon, obstacle_gap) +
    (v_e^2 - v_o^2) / (2 max_decel); needs ``boxes.v_end``).  Margin and standstill gap
    bound the approach: a vehicle already closer than them at t = 0 must not come any
    closer, but keeping the current gap is no collision.  ``behind`` (N,) marks vehicles that start behind the ego
    (:func:`starts_behind`): they count only at samples where the ego's body is
    outside its current lane.  The safety cost is the peak 1 / (gap + 1 m) to
    vehicles ahead in the ego's corridor.
    """
    n_k, n_o = boxes.cx.shape
    kk, nn = np.nonzero(np.ones((n_k, n_o), dtype=bool))
    pr = make_pairs(boxes, kk, nn, behind, None)
    in_lane = ego_in_lane(d, p) if behind is not None and s.shape[0] else None
    ext = ego_extents(s, d, s_d, d_d, p)
    collide, risk, _ = collision_terms(ext, s_d, in_lane, pr, p)
    return collide, risk


CheckItem = tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray,
                  "np.ndarray | None", _Pairs]  # (ext, s_d, in_lane, pairs) of collision_terms


class Stacked(NamedTuple):
    """The candidates' inputs of several checks already side by side (rows check by check):
    ego box extents, speeds and (None: no check has them) lane flags, set on every row."""

    ext: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # (C, K) each
    s_d: np.ndarray  # (C, K)
    in_lane: np.ndarray | None  # (C, K)


def collision_terms_batch(items: list[CheckItem], p: LatticeParams,
                          stacked: Stacked | None = None
                          ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:  # fmt: skip
    """:func:`collision_terms` of several checks (each its own candidates against its own
    pairs) at once, bit for bit: every (candidate, pair) entry of every check in one flat
    array, the per-candidate reductions by segments (minima and "any" are exact), the
    headway's sum per check as :func:`collision_terms` sums it.  ``stacked``: the items'
    inputs side by side, if at hand (they are not concatenated again)."""
    out: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = [None] * len(items)
    live = []
    for j, (ext, s_d, in_lane, pr) in enumerate(items):
        if s_d.shape[0] == 0 or pr.k.size == 0:
            out[j] = collision_terms(ext, s_d, in_lane, pr, p)
        else:
            live.append(j)
    if live:
        if stacked is not None and len(live) < len(items):  # the rows of the live checks
            keep = np.zeros(len(items), dtype=bool)
            keep[live] = True
            rows = np.repeat(keep, [it[1].shape[0] for it in items])
            stacked = Stacked(tuple(e[rows] for e in stacked.ext), stacked.s_d[rows],  # type: ignore[arg-type]
                              None if stacked.in_lane is None else stacked.in_lane[rows])
        for j, res in zip(live, _terms_flat([items[j] for j in live], p, stacked)):
            out[j] = res
    return [r for r in out if r is not None]


class _Flat(NamedTuple):
    """The entries (candidate c, pair j) of several checks, candidate-major."""

    row: np.ndarray  # (E,) candidate (row of the stacked candidates)
    pair: np.ndarray  # (E,) pair (of the stacked pairs)
    k: np.ndarray  # (E,) its sample
    veh: np.ndarray  # (E,) its vehicle (of the stacked vehicles)
    cand_start: np.ndarray  # (C,) first entry of each candidate
    n_c: list[int]  # candidates per check
    n_p: list[int]  # pairs per check


def _flat_entries(items: list[CheckItem]) -> _Flat:
    """Index arrays of every (candidate, pair) entry."""
    n_c = [it[1].shape[0] for it in items]
    n_p = [it[3].k.size for it in items]
    p_off = np.cumsum([0] + n_p[:-1])
    v_off = np.cumsum([0] + [it[3].n_veh for it in items[:-1]])
    per_cand = np.repeat(n_p, n_c)  # pairs of each candidate
    cand_start = np.concatenate([[0], np.cumsum(per_cand)[:-1]])
    n_e = int(per_cand.sum())
    pair = (np.arange(n_e) - np.repeat(cand_start, per_cand)
            + np.repeat(np.repeat(p_off, n_c), per_cand))  # fmt: skip
    k = np.concatenate([it[3].k for it in items])[pair]
    veh = np.concatenate([it[3].n + o for it, o in zip(items, v_off)])[pair]
    row = np.repeat(np.arange(len(per_cand)), per_cand)
    return _Flat(row, pair, k, veh, cand_start, n_c, n_p)


def _cat_pairs(items: list[CheckItem], name: str, default: float | bool = 0.0) -> np.ndarray:
    """A field of every check's pairs, stacked (``default`` where a check has none)."""
    parts = []
    for it in items:
        a = getattr(it[3], name)
        parts.append(np.full(it[3].k.size, default) if a is None else np.asarray(a))
    return np.concatenate(parts)


def _near_now(items: list[CheckItem], f: _Flat, gap: np.ndarray, creep: np.ndarray,
              first: np.ndarray, p: LatticeParams) -> tuple[np.ndarray, np.ndarray]:
    """Per stacked vehicle: the gap now (inf: none) and the threshold of the approach
    check (as :func:`collision_terms`); ``first``: the stacked pairs at sample 0."""
    nearest = np.full(first.size, np.inf)
    sel = first[f.pair]
    np.minimum.at(nearest, f.pair[sel], gap[sel])  # min over the candidates (exact)
    n_veh = [it[3].n_veh for it in items]
    veh_of_pair = np.concatenate([it[3].n + o for it, o in
                                  zip(items, np.cumsum([0] + n_veh[:-1]))])  # fmt: skip
    near0 = np.full(int(sum(n_veh)), np.inf)
    near0[veh_of_pair[first]] = nearest[first]
    creep_v = np.repeat(creep, n_veh)
    close = (near0 >= 0.0) & (near0 < p.margin_lon)
    return near0, np.where(close, near0 - creep_v - p.tolerance, p.margin_lon)


def _stack(items: list[CheckItem], stacked: Stacked | None) -> tuple[Stacked, bool]:
    """The checks' candidate inputs side by side (``stacked`` if it has what is needed), and
    whether any check has lane flags."""
    lanes = any(it[2] is not None for it in items)
    if stacked is None or (lanes and stacked.in_lane is None):
        stacked = Stacked(tuple(np.concatenate([it[0][i] for it in items])  # type: ignore[arg-type]
                                for i in range(4)), np.concatenate([it[1] for it in items]),
                          None if not lanes else np.concatenate(
                              [np.zeros(it[1].shape, dtype=bool) if it[2] is None else it[2]
                               for it in items]))  # fmt: skip
    return stacked, lanes


def _creep(items: list[CheckItem], p: LatticeParams) -> np.ndarray:
    """Per check: what a crawling ego covers while it stops (0 above ``speed_floor``)."""
    creep = np.zeros(len(items))
    for j, it in enumerate(items):
        v0 = max(float(it[1][0, 0]), 0.0)
        creep[j] = v0 * (p.dt + v0 / p.max_decel) if v0 <= p.speed_floor else 0.0
    return creep


def _terms_flat(items: list[CheckItem], p: LatticeParams, stacked: Stacked | None = None
                ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:  # fmt: skip
    """:func:`collision_terms_batch` of checks that all have candidates and pairs: the
    compiled loop of :mod:`grdf.planning.checks_kernel` (the same doubles) when numba is
    installed, else :func:`_terms_flat_numpy`."""
    from grdf import jit

    if not jit.JIT:
        return _terms_flat_numpy(items, p, stacked)
    from grdf.planning.checks_kernel import collision_loop

    stacked, lanes = _stack(items, stacked)
    ex_lo, ex_hi, ey_lo, ey_hi = (np.ascontiguousarray(e, dtype=np.float64) for e in stacked.ext)
    s_d = np.ascontiguousarray(stacked.s_d, dtype=np.float64)
    in_lane = (np.ascontiguousarray(stacked.in_lane) if lanes and stacked.in_lane is not None
               else np.zeros((1, 1), dtype=bool))  # fmt: skip
    n_p = [it[3].k.size for it in items]
    offsets = [np.cumsum([0] + sizes).astype(np.int64) for sizes in (
        [it[1].shape[0] for it in items], n_p, [it[3].n_veh for it in items],
        [it[3].starts.size for it in items])]  # fmt: skip
    cat = [np.ascontiguousarray(np.concatenate([getattr(it[3], f) for it in items]), dtype=dt)
           for f, dt in (("k", np.int64), ("n", np.int64), ("starts", np.int64),
                         ("k_starts", np.int64))]  # fmt: skip
    pairs = (cat[0], cat[1], *(np.ascontiguousarray(_cat_pairs(items, f), dtype=np.float64)
                               for f in ("x_lo", "x_hi", "y_lo", "y_hi")))  # fmt: skip
    flags, v_last = _pair_flags(items, n_p)
    c = np.array([p.margin_lat, p.margin_lon, p.tolerance, p.max_decel,
                  max(p.margin_lon, p.obstacle_gap), p.obstacle_gap, p.obstacle_time_gap])
    collide, risk, short = collision_loop(
        (ex_lo, ex_hi, ey_lo, ey_hi), s_d, in_lane, offsets[0], offsets[1], offsets[2], pairs,
        flags, v_last,
        cat[2], cat[3], offsets[3], _creep(items, p), c)  # fmt: skip
    return _split_terms(items, collide, risk, short, p)


def _pair_flags(items: list[CheckItem], n_p: list[int]
                ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """(P,) over the checks' pairs: behind the ego in a check with lane flags, at sample 0,
    at the last sample with a predicted speed (and that speed), exempt."""
    behind, first, last = (np.zeros(sum(n_p), dtype=bool) for _ in range(3))
    v_last = np.zeros(sum(n_p))
    for it, o in zip(items, np.cumsum([0] + n_p[:-1])):
        pr = it[3]
        if it[2] is not None:
            behind[pr.behind + o] = True
        first[pr.first + o] = True
        if pr.v_last is not None and pr.last.size:
            last[pr.last + o] = True
            v_last[pr.last + o] = pr.v_last
    exempt = _cat_pairs(items, "exempt", False).astype(bool)
    return (behind, first, last, exempt), v_last


def _split_terms(items: list[CheckItem], collide: np.ndarray, risk: np.ndarray,
                 short: np.ndarray, p: LatticeParams
                 ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:  # fmt: skip
    """Per check its candidates' (collide, risk, headway); the headway's mean square summed
    by ``np.einsum`` as :func:`_headway` sums it."""
    out, c0, s0 = [], 0, 0
    for it in items:
        n, m = it[1].shape[0], it[3].starts.size
        if p.w_headway > 0.0:
            sh = short[s0 : s0 + n * m].reshape(n, m).copy()
            headway = np.einsum("ck,ck->c", sh, sh) / it[1].shape[1]
        else:
            headway = np.zeros(n)
        out.append((collide[c0 : c0 + n], risk[c0 : c0 + n], headway))
        c0, s0 = c0 + n, s0 + n * m
    return out


def _terms_flat_numpy(items: list[CheckItem], p: LatticeParams, stacked: Stacked | None = None
                      ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:  # fmt: skip
    """:func:`_terms_flat` in NumPy steps on the flat array of all (candidate, pair) entries
    (the compiled loop's reference)."""
    f = _flat_entries(items)
    stacked, lanes = _stack(items, stacked)
    ex_lo, ex_hi, ey_lo, ey_hi = (np.ascontiguousarray(e) for e in stacked.ext)
    s_d = np.ascontiguousarray(stacked.s_d)
    pair, at = f.pair, f.row * s_d.shape[1] + f.k  # (entry -> flat (candidate, sample))
    front = _cat_pairs(items, "x_lo").take(pair)
    np.subtract(front, ex_hi.ravel().take(at), out=front)
    rear = ex_lo.ravel().take(at)
    np.subtract(rear, _cat_pairs(items, "x_hi").take(pair), out=rear)
    ahead = front > rear  # the other's centre is ahead of the ego's
    gap = np.maximum(front, rear, out=front)
    lat = _cat_pairs(items, "y_lo").take(pair)
    np.subtract(lat, ey_hi.ravel().take(at), out=lat)
    lat2 = ey_lo.ravel().take(at)
    np.subtract(lat2, _cat_pairs(items, "y_hi").take(pair), out=lat2)
    far = np.maximum(lat, lat2, out=lat) >= p.margin_lat  # laterally clear
    (behind, first, last, exempt), v_last = _pair_flags(items, f.n_p)
    if lanes and stacked.in_lane is not None:
        # (rows of checks without lane flags: their pairs are not flagged behind)
        far |= behind.take(pair) & np.ascontiguousarray(stacked.in_lane).ravel().take(at)
    np.copyto(gap, np.inf, where=far)
    creep = _creep(items, p)
    near0, thr = _near_now(items, f, gap, creep, first, p)
    collide = np.logical_or.reduceat(gap < thr.take(f.veh), f.cand_start)
    np.copyto(gap, np.inf, where=~ahead)  # vehicles ahead in the ego's corridor
    risk = 1.0 / (np.maximum(np.minimum.reduceat(gap, f.cand_start), 0.0) + 1.0)
    collide |= _terminal(items, f, gap, s_d, near0, creep, (last, v_last), p)
    headway = _headway(items, f, gap, s_d, exempt, p)
    out, c0 = [], 0
    for n_c, h in zip(f.n_c, headway):
        out.append((collide[c0 : c0 + n_c], risk[c0 : c0 + n_c], h))
        c0 += n_c
    return out


def _terminal(items: list[CheckItem], f: _Flat, gap: np.ndarray, s_d: np.ndarray,
              near0: np.ndarray, creep: np.ndarray, ends: tuple[np.ndarray, np.ndarray],
              p: LatticeParams) -> np.ndarray:
    """Per candidate: the terminal safety check fails (as :func:`collision_terms`);
    ``ends``: the stacked pairs at the last sample with a predicted speed, and that speed."""
    last, v_last = ends
    if not last.any():
        return np.zeros(len(f.cand_start), dtype=bool)
    sel = last[f.pair].nonzero()[0]
    ve = np.maximum(s_d[f.row[sel], -1], 0.0)
    vl = v_last[f.pair[sel]]
    brake = np.maximum(ve * ve - vl**2, 0.0) / (2.0 * p.max_decel)
    standstill = max(p.margin_lon, p.obstacle_gap)
    now = near0[f.veh[sel]]
    creep_e = np.repeat(creep, [it[1].shape[0] * it[3].k.size for it in items])[sel]
    static = np.where((now >= 0.0) & (now < standstill), now - creep_e, standstill)
    bad = np.zeros(f.row.size, dtype=bool)
    bad[sel] = gap[sel] < static + brake - p.tolerance
    return np.logical_or.reduceat(bad, f.cand_start)


def _segments(items: list[CheckItem], f: _Flat) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (candidate, sample) segments of the entries, candidate by candidate, each
    check's samples with pairs in turn: their candidate (row), first entry and sample."""
    m = np.array([it[3].starts.size for it in items], dtype=int)  # segments per candidate
    m_c = np.repeat(m, f.n_c)
    rows = np.repeat(np.arange(m_c.size), m_c)
    seg0 = np.cumsum(m_c) - m_c  # first segment of each candidate
    item_off = np.cumsum(m) - m  # first segment of each check in the stacked starts
    at = np.arange(rows.size) - seg0[rows] + np.repeat(item_off, f.n_c)[rows]
    starts = f.cand_start[rows] + np.concatenate([it[3].starts for it in items])[at]
    return rows, starts, np.concatenate([it[3].k_starts for it in items])[at]


def _exempt_minima(exempt: np.ndarray, f: _Flat, gap: np.ndarray, starts: np.ndarray
                   ) -> np.ndarray:  # fmt: skip
    """Per segment (first entries ``starts``) the least gap of its entries whose pair is
    ``exempt`` (inf: none); with that of the other entries, the segment's minimum (minima
    are exact in any order)."""
    e = exempt.take(f.pair).nonzero()[0]
    out = np.full(starts.size, np.inf)
    np.minimum.at(out, np.searchsorted(starts, e, side="right") - 1, gap[e])
    return out


def _headway(items: list[CheckItem], f: _Flat, gap: np.ndarray, s_d: np.ndarray,
             exempt: np.ndarray, p: LatticeParams) -> list[np.ndarray]:
    """Per check, the headway cost of its candidates (as :func:`collision_terms`);
    ``exempt``: the stacked pairs whose vehicle is the decision's reference."""
    if p.w_headway <= 0.0:
        return [np.zeros(n) for n in f.n_c]
    rows, starts, k_seg = _segments(items, f)
    if exempt.any():
        g_other = np.minimum.reduceat(np.where(exempt.take(f.pair), np.inf, gap), starts)
        g = np.minimum(g_other, _exempt_minima(exempt, f, gap, starts))  # (of all entries)
        g = np.where(g < g_other, np.inf, g_other)  # nearest is the reference: no cost
    else:
        g = np.minimum.reduceat(gap, starts)
    want = p.obstacle_gap + p.obstacle_time_gap * np.maximum(s_d[rows, k_seg], 0.0)
    short = np.maximum(want - g, 0.0)
    out, s0 = [], 0
    for it, n in zip(items, f.n_c):
        m = it[3].starts.size
        sh = short[s0 : s0 + n * m].reshape(n, m).copy()  # (as collision_terms' array)
        out.append(np.einsum("ck,ck->c", sh, sh) / it[1].shape[1])
        s0 += n * m
    return out
