"""Several lattice plans at once: :func:`plan_batch`, bit for bit :func:`plan` per request.

The execution layer plans every CAV of a platoon at the same instant.  One
:func:`grdf.planning.lattice.plan` call spends most of its time in the overhead of a few
hundred NumPy calls on small arrays (~50-100 trajectory rows of 41 samples), so
:func:`plan_batch` stacks the requests' trajectory rows into one array and runs the
row-wise stages once for all of them: the polynomial coefficients (Werling 2010, the
quintic / quartic boundary-value solutions of :mod:`grdf.planning.polynomials`), their
evaluation on the grid, the dynamic stability checker, the combined (lateral) limits, the
road check and the cost without the collision terms.  The settings (kept vehicles,
predictions, end states) are made for all requests at once too, and the collision checks,
cheapest first, go round by round: each round's batches of all requests still checking
in one :func:`grdf.planning.checks.collision_terms_batch` call (:func:`check_rounds`).

Bit for bit: every batched stage is elementwise or reduces along a row's own samples, so
a row's numbers do not depend on the rows stacked with it; a request's scalars
(its start state, reference speed, ...) become per-row columns with the same IEEE
operations.  ``tests/planning/test_batch.py`` and ``benchmarks/planner_digest.py
--cross-check`` compare the results with :func:`plan`'s.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from grdf.errors import params_or_default
from grdf.planning.checks import (
    CheckItem,
    Stacked,
    _Pairs,
    collision_terms_batch,
    dynamics_ok,
    ego_extents,
    lateral_dynamics_ok,
    make_pairs_stacked,
)
from grdf.planning.lattice import (
    _base_cost_to,
    _braking_stage,
    _calm,
    _cheapest,
    _check_inputs,
    _CheckContext,
    _Checked,
    _emergency_result,
    _evaluate_rows,
    _Grid,
    _grid,
    _jerk2,
    _quartic_into,
    _quintic_into,
    _Rows,
    _Setting,
    _start_states,
    overshoot,
)
from grdf.planning.prediction import (
    Boxes,
    near_pairs_stacked,
    predict_boxes,
    predict_boxes_stacked,
    predict_constant_accel,
)
from grdf.planning.targets_batch import TargetInputs, longitudinal_targets_batch
from grdf.planning.types import (
    DEFAULT_PARAMS,
    Decision,
    FrenetState,
    LatticeParams,
    PlanResult,
    Surroundings,
)
from grdf.sim.road import lane_index

Request = tuple[FrenetState, Decision, Surroundings]


class _Prepared(NamedTuple):
    """One request after the input checks and its setting."""

    state: FrenetState  # where the candidates start
    actual: FrenetState  # where the emergency trajectory starts
    decision: Decision
    st: _Setting


class _Stack(NamedTuple):
    """The trajectory rows of every request stacked: request b owns rows off[b]:off[b+1]
    laid out as :class:`grdf.planning.lattice._Rows` describes."""

    pos: np.ndarray  # [m] (R, K)
    vel: np.ndarray  # [m/s] (R, K)
    acc: np.ndarray  # [m/s^2] (R, K)
    jerk: np.ndarray  # [m/s^3] (R, K)
    jerk2: np.ndarray  # [m^2/s^5] (R,)
    T: np.ndarray  # [s] (R,)
    start: np.ndarray  # (R,) quintic rows: start value (lateral: d now); others 0
    end: np.ndarray  # (R,) quintic rows: end value (lateral: the centre line); others 0
    off: list[int]  # (B + 1,) first row of each request
    n_l: list[int]  # lateral rows per horizon of each request
    n_m: list[int]  # longitudinal rows per horizon of each request

    def rows(self, b: int, n_h: int) -> _Rows:
        """Request b's rows (views)."""
        lo, hi = self.off[b], self.off[b + 1]
        return _Rows(self.pos[lo:hi], self.vel[lo:hi], self.acc[lo:hi], self.jerk2[lo:hi],
                     self.T[lo:hi], n_h, self.n_l[b], self.n_m[b])  # fmt: skip


class _Scene(NamedTuple):
    """Every request's vehicles (without its followers), request by request, side by side."""

    others: Surroundings  # (N,)
    boxes: Boxes  # their predicted boxes, half extents (K, N)
    n_veh: np.ndarray  # (B,) vehicles of each request


class _Kept(NamedTuple):
    """Every request's vehicles without its followers."""

    per: list[Surroundings]  # (B,) each request's
    all: Surroundings | None  # all requests' side by side (None: only some give headings)
    n: np.ndarray  # (B,) vehicles of each request


def _kept(reqs: Sequence[Request], starts: Sequence[FrenetState], p: LatticeParams
          ) -> _Kept:  # fmt: skip
    """Each request's vehicles without its followers (:func:`drop_followers`), the flags of
    all requests' vehicles at once (elementwise, the same operations); unless only some
    requests give headings, the kept vehicles of all requests by one selection per field
    (as Surroundings.select: float arrays) and each request's as views of them."""
    o = [r[2] for r in reqs]
    n = np.array([a.x.size for a in o], dtype=int)
    same = len({a.heading is None for a in o}) == 1
    names = Surroundings._fields[: 8 if same and o[0].heading is not None else 7]
    cat = [np.concatenate([getattr(a, f) for a in o]) for f in names]
    x, y, length, width = cat[0], cat[1], cat[5], cat[6]
    owner = np.repeat(np.arange(len(o)), n)
    s0 = np.array([st.s for st in starts], dtype=float)[owner]
    d0 = np.array([st.d for st in starts], dtype=float)[owner]
    front_o = x - p.rear_overhang + length
    behind = front_o < s0 - p.rear_overhang
    drop = behind & (np.abs(y - d0) < 0.5 * (width + p.ego_width) + p.margin_lat)
    lo = np.concatenate([[0], np.cumsum(n)]).tolist()
    if not same:
        some = np.bincount(owner[drop], minlength=len(o)) > 0
        per = [a.select((~drop[lo[b] : lo[b + 1]]).nonzero()[0]) if some[b] else a
               for b, a in enumerate(o)]  # fmt: skip
        return _Kept(per, None, np.array([a.x.size for a in per], dtype=int))
    if drop.any():
        keep = (~drop).nonzero()[0]
        cat = [np.asarray(c, dtype=float)[keep] for c in cat]
        n = n - np.bincount(owner[drop], minlength=len(o))
        lo = np.concatenate([[0], np.cumsum(n)]).tolist()
    if len(cat) == 7:
        cat.append(None)  # type: ignore[arg-type]  # (no headings)
    x, y, vx, vy, ax, length, width, hd = cat
    per = [Surroundings(x[a:b], y[a:b], vx[a:b], vy[a:b], ax[a:b], length[a:b], width[a:b],
                        None if hd is None else hd[a:b])
           for a, b in zip(lo[:-1], lo[1:])]  # fmt: skip
    return _Kept(per, Surroundings(x, y, vx, vy, ax, length, width, hd), n)


def _columns(kept: _Kept, decisions: Sequence[Decision]
             ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], list[int], np.ndarray]:  # fmt: skip
    """(x, vx, ax) of the prediction columns: each request's vehicles, then its follow
    target (as np.append in _predict_all); the first column of each request (B + 1,) and
    the columns of the vehicles."""
    a = kept.all
    if a is None:
        a = Surroundings(*(np.concatenate([np.asarray(getattr(o, f)) for o in kept.per])
                           for f in Surroundings._fields[:7]))  # fmt: skip
    follow = [d.follow for d in decisions]
    has_f = np.array([f is not None for f in follow], dtype=int)
    bounds = np.concatenate([[0], np.cumsum(kept.n + has_f)])
    n_all = int(kept.n.sum())
    first = np.cumsum(kept.n) - kept.n
    inner = np.repeat(bounds[:-1] - first, kept.n) + np.arange(n_all)
    tcol = bounds[1:][has_f > 0] - 1
    out = []
    for veh, name in zip((a.x, a.vx, a.ax), ("s", "speed", "accel")):
        v = np.asarray(veh)  # (the dtype of the concatenation with the targets' floats)
        col = np.empty(int(bounds[-1]), np.result_type(v.dtype, np.float64) if tcol.size
                       else v.dtype)  # fmt: skip
        col[inner] = veh
        col[tcol] = np.array([getattr(f, name) for f in follow if f is not None], dtype=float)
        out.append(col)
    return (out[0], out[1], out[2]), bounds.tolist(), inner


def _settings(reqs: Sequence[Request], g: _Grid, p: LatticeParams
              ) -> tuple[list[_Prepared], _Scene]:  # fmt: skip
    """Checks, start states and settings of every request (as :func:`plan` and
    :func:`grdf.planning.lattice._setting`), the predictions of all requests' vehicles
    (and follow targets) in one call each: they are elementwise per vehicle."""
    starts = []
    for state, decision, others in reqs:
        _check_inputs(state, decision, others, p)
        starts.append(_start_states(state, p))
    kept = _kept(reqs, [s for s, _ in starts], p)
    (x, vx, ax), bounds, inner = _columns(kept, [r[1] for r in reqs])
    pos, vel, acc = predict_constant_accel(x, vx, ax, g.t)
    boxes, scene = _boxes(kept, g, p, pos[:, inner])
    centres = [_centres(start, decision, p) for (start, _), (_, decision, _) in zip(starts, reqs)]
    tgt = TargetInputs([s for s, _ in starts], [r[1] for r in reqs], scene.n_veh.tolist(),
                       scene.others.x, (pos, vel, acc), bounds, boxes, [c[1] for c in centres])
    ends = longitudinal_targets_batch(tgt, g.h_idx, p)
    out = []
    for b, ((_, decision, _), o) in enumerate(zip(reqs, kept.per)):
        lo, hi = bounds[b], bounds[b + 1]
        pred = (pos[:, lo:hi], vel[:, lo:hi], acc[:, lo:hi])
        centre, cs, lat_d = centres[b]
        st = _Setting(centre, cs, lat_d, o, pred, boxes[b], ends[b])
        out.append(_Prepared(starts[b][0], starts[b][1], decision, st))
    return out, scene


def _centres(start: FrenetState, decision: Decision, p: LatticeParams
             ) -> tuple[float, np.ndarray, np.ndarray]:  # fmt: skip
    """Centre line of the current lane, the lateral target lines and the lateral end
    positions (as :func:`grdf.planning.lattice._setting`)."""
    centre = float(lane_index(start.d, p.lane_width)) * p.lane_width
    centres = sorted({float(decision.target_d), centre})
    lat_d = np.array(sorted({c + w for c in centres for w in p.lateral_offsets}))
    return centre, np.array(centres), lat_d


def _boxes(kk: _Kept, g: _Grid, p: LatticeParams, x_pred: np.ndarray
           ) -> tuple[list[Boxes], _Scene]:  # fmt: skip
    """Predicted boxes of each request's vehicles (x_pred: their predicted positions side by
    side), at once unless some requests give headings and others not; and the scene."""
    kept, n = kk.per, kk.n
    bounds = np.concatenate([[0], np.cumsum(n)]).tolist()
    if kk.all is not None:
        boxes, cat = predict_boxes_stacked(kk.all, g.t, p, x_pred, bounds)
        return boxes, _Scene(kk.all, cat, n)
    # some requests give headings, others not: request by request
    x, y, vx, vy, ax, length, width = (np.concatenate(c) for c in zip(*(o[:7] for o in kept)))
    boxes = [predict_boxes(o, g.t, p, x_pred[:, bounds[b] : bounds[b + 1]])
             for b, o in enumerate(kept)]  # fmt: skip
    cx, cy, hx, hy = (np.concatenate([np.broadcast_to(getattr(b, f), b.cx.shape)
                                      for b in boxes], axis=1)
                      for f in ("cx", "cy", "hx", "hy"))  # fmt: skip
    cat = Boxes(cx, cy, hx, hy, np.concatenate([np.asarray(b.v_end) for b in boxes]))
    return boxes, _Scene(Surroundings(x, y, vx, vy, ax, length, width), cat, n)


def _layout(preps: Sequence[_Prepared], n_h: int) -> tuple[list[int], list[int], list[int]]:
    """Row offsets (B + 1,), lateral and longitudinal rows per horizon of each request."""
    n_l = [int(q.st.lat_d.size) for q in preps]
    n_m = [int(q.st.ends.s1.shape[1] + q.st.ends.vk_v.shape[1]) for q in preps]
    off = [0]
    for lb, mb in zip(n_l, n_m):
        off.append(off[-1] + n_h * (lb + mb))
    return off, n_l, n_m


class _Pattern(NamedTuple):
    """Where one request's rows of each kind lie (rows relative to its first) and their
    horizon, for given rows per horizon: lateral (L), quintic (Q) and quartic (V)."""

    rows: tuple[np.ndarray, np.ndarray, np.ndarray]  # lateral, quintic, quartic rows
    T: tuple[np.ndarray, np.ndarray, np.ndarray]  # [s] their horizons
    rows_h: np.ndarray  # horizon index of every row, in row order
    lat: np.ndarray  # lateral end position of each lateral row (index into lat_d)


@functools.lru_cache(maxsize=512)
def _pattern(T: tuple[float, ...], n_l: int, n_q: int, n_v: int) -> _Pattern:
    """The row layout of :func:`grdf.planning.lattice._sample_rows` (read-only arrays)."""
    n_h, n_m = len(T), n_q + n_v
    Ta = np.asarray(T, dtype=float)
    hh = np.arange(n_h)
    first = n_h * n_l + hh[:, None] * n_m  # first longitudinal row of each horizon
    rows = (np.arange(n_h * n_l), (first + np.arange(n_q)).ravel(),
            (first + n_q + np.arange(n_v)).ravel())
    Ts = (np.repeat(Ta, n_l), np.repeat(Ta, n_q), np.repeat(Ta, n_v))
    rows_h = np.concatenate([np.repeat(hh, n_l), np.repeat(hh, n_m)])
    lat = np.tile(np.arange(n_l), n_h)  # (as np.tile(lat_d, n_h) in _sample_rows)
    for a in (*rows, *Ts, rows_h, lat):
        a.setflags(write=False)
    return _Pattern(rows, Ts, rows_h, lat)


def _coefficients(preps: Sequence[_Prepared], g: _Grid, off: list[int], n_l: list[int],
                  n_m: list[int]) -> tuple[np.ndarray, ...]:  # fmt: skip
    """Coefficients (R, 6), horizon index (R,) and, for the lateral rows, start and end
    values (R,) of every row (others 0): one :func:`_quintic_into` for the lateral rows of
    all requests (end speed and acceleration 0, as in _sample_rows), one for the
    longitudinal quintics and one :func:`_quartic_into` for the quartics."""
    T = tuple(g.T.tolist())
    pats = [_pattern(T, n_l[b], q.st.ends.s1.shape[1], q.st.ends.vk_v.shape[1])
            for b, q in enumerate(preps)]  # fmt: skip
    rows = [np.concatenate([pt.rows[i] + o for pt, o in zip(pats, off)]) for i in range(3)]
    Ts = [np.concatenate([pt.T[i] for pt in pats]) for i in range(3)]
    counts = [[pt.rows[i].size for pt in pats] for i in range(3)]
    lat0 = np.array([(q.state.d, q.state.d_d, q.state.d_dd) for q in preps])
    lon0 = np.array([(q.state.s, q.state.s_d, q.state.s_dd) for q in preps])
    coeffs = np.empty((off[-1], 6))
    start, end = np.zeros(off[-1]), np.zeros(off[-1])
    c = np.empty((rows[0].size, 6))
    d0, v0, a0 = np.repeat(lat0, counts[0], axis=0).T
    d1 = np.concatenate([q.st.lat_d[pt.lat] for q, pt in zip(preps, pats)])
    _quintic_into(c, d0, v0, a0, d1, 0.0, 0.0, Ts[0])
    coeffs[rows[0]], start[rows[0]], end[rows[0]] = c, d0, d1
    c = np.empty((rows[1].size, 6))
    s0, v0, a0 = np.repeat(lon0, counts[1], axis=0).T
    e = [q.st.ends for q in preps]
    s1, v1, a1 = (np.concatenate([x.ravel() for x in col])
                  for col in zip(*((x.s1, x.v1, x.a1) for x in e)))  # fmt: skip
    _quintic_into(c, s0, v0, a0, s1, v1, a1, Ts[1])
    coeffs[rows[1]] = c
    c = np.empty((rows[2].size, 6))
    s0, v0, a0 = np.repeat(lon0, counts[2], axis=0).T
    _quartic_into(c, s0, v0, a0, np.concatenate([x.vk_v.ravel() for x in e]), Ts[2])
    coeffs[rows[2]] = c
    return coeffs, np.concatenate([pt.rows_h for pt in pats]), start, end


def _stack_rows(preps: Sequence[_Prepared], g: _Grid) -> _Stack:
    """Every request's trajectory rows, evaluated on the grid at once."""
    off, n_l, n_m = _layout(preps, g.T.size)
    coeffs, rows_h, start, end = _coefficients(preps, g, off, n_l, n_m)
    rows_T = g.T[rows_h]
    pos, vel, acc, jerk = _evaluate_rows(coeffs, rows_h, g, off)
    return _Stack(pos, vel, acc, jerk, _jerk2(coeffs, rows_T), rows_T, start, end, off, n_l,
                  n_m)  # fmt: skip


class _Cands(NamedTuple):
    """Candidates of every request: lateral and longitudinal rows (of the stack), their
    request, and per request the number generated (H * L * M)."""

    li: np.ndarray  # (C,) row of the lateral profile
    mi: np.ndarray  # (C,) row of the longitudinal profile
    req: np.ndarray  # (C,) request index, non-decreasing
    n_cand: list[int]


@functools.lru_cache(maxsize=512)
def _combination_rows(n_h: int, n_l: int, n_m: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows (li, mi) of every candidate of :func:`grdf.planning.lattice._combinations`
    (relative to the request's first row; read-only)."""
    n_lat = n_h * n_l
    k = np.arange(n_h * n_l * n_m)  # candidate k = (h * L + l) * M + m
    li, mi = k // n_m, n_lat + (k // (n_l * n_m)) * n_m + k % n_m
    li.setflags(write=False)
    mi.setflags(write=False)
    return li, mi


def _admissible(preps: Sequence[_Prepared], sk: _Stack, calm: np.ndarray, n_h: int,
                p: LatticeParams) -> _Cands:  # fmt: skip
    """The checks that need no other vehicle (as :func:`plan`: longitudinal limits and stop
    wall, combinations, combined lateral limits, road edges), for all requests at once."""
    ok = dynamics_ok(sk.vel, sk.acc, sk.jerk, p)  # (R,) row-wise, the lateral rows unused
    walls = [(b, q.decision.stop_s) for b, q in enumerate(preps) if q.decision.stop_s is not None]
    for b, stop_s in walls:  # the stop position is a virtual wall
        r0, r1 = sk.off[b], sk.off[b + 1]
        ok[r0:r1] &= sk.pos[r0:r1, -1] <= float(stop_s) + p.tolerance
    combos = [_combination_rows(n_h, sk.n_l[b], sk.n_m[b]) for b in range(len(preps))]
    n_cand = [c[0].size for c in combos]
    li = np.concatenate([c[0] + o for c, o in zip(combos, sk.off)])
    mi = np.concatenate([c[1] + o for c, o in zip(combos, sk.off)])
    req = np.repeat(np.arange(len(preps)), n_cand)
    pre = ok[mi].nonzero()[0]  # (as _combinations: admissible longitudinal rows)
    li, mi, req = li[pre], mi[pre], req[pre]
    chk = (~calm[li]).nonzero()[0]
    keep = np.ones(li.size, dtype=bool)
    if chk.size:
        v, a = sk.vel, sk.acc
        keep[chk] = lateral_dynamics_ok(v[mi[chk]], a[mi[chk]], v[li[chk]], a[li[chk]], p)
    # road edges (road_ok): the lateral row's extremes against the request's bounds
    lo = -0.5 * p.lane_width + 0.5 * p.ego_width
    hi = (p.lanes_count - 0.5) * p.lane_width - 0.5 * p.ego_width
    d_lo = np.array([min(lo, q.state.d) - p.tolerance for q in preps])
    d_hi = np.array([max(hi, q.state.d) + p.tolerance for q in preps])
    keep &= (sk.pos.min(axis=1)[li] >= d_lo[req]) & (sk.pos.max(axis=1)[li] <= d_hi[req])
    return _Cands(li[keep], mi[keep], req[keep], n_cand)


def _costs(preps: Sequence[_Prepared], sk: _Stack, c: _Cands, n_h: int,
           p: LatticeParams) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Cost without the collision terms and "follows the reference vehicle" of every
    candidate (as :func:`grdf.planning.lattice._polynomial_costs` per request)."""
    ref = np.array([q.decision.ref_speed for q in preps], dtype=float)[c.req]
    tgt = np.array([q.decision.target_d for q in preps], dtype=float)[c.req]
    base = _base_cost_to(sk.pos, sk.vel, sk.jerk2, sk.T, c.li, c.mi, ref[:, None],
                         tgt[:, None], p)  # fmt: skip
    if p.w_overshoot > 0:
        # (lateral rows: from d now to the row's centre line; other rows unused)
        base = base + p.w_overshoot * overshoot(sk.pos, sk.start, sk.end)[c.li] ** 2
    follows = np.array([q.decision.follow is not None for q in preps])
    is_follow = np.zeros(c.li.size, dtype=bool)
    if follows.any():
        s_ref = np.array([q.st.pred[0][-1, q.st.others.x.size] - q.decision.follow.gap
                          if q.decision.follow is not None else 0.0 for q in preps])  # fmt: skip
        fm = follows[c.req]
        gap_cost = base + p.w_gap * (sk.pos[c.mi, -1] - s_ref[c.req]) ** 2
        base = np.where(fm, gap_cost, base)
        n_lat = n_h * np.asarray(sk.n_l)
        m_loc = c.mi - np.asarray(sk.off[:-1])[c.req] - n_lat[c.req]
        is_follow = fm & (m_loc % np.asarray(sk.n_m)[c.req] < len(p.follow_gap_offsets))
    return base, is_follow


class _CandPaths(NamedTuple):
    """Every candidate's paths along and across the road (C, K), as _check_candidates
    gathers them per request, and per request (B,) whether any of its paths moves
    laterally (its ego boxes turn with the paths; else they are aligned with the road)."""

    s: np.ndarray  # [m]
    d: np.ndarray  # [m]
    s_d: np.ndarray  # [m/s]
    d_d: np.ndarray  # [m/s]
    moving: np.ndarray  # (B,) bool


def _paths(sk: _Stack, c: _Cands, n_req: int) -> _CandPaths:
    """Every candidate's paths; the ego boxes are made per check batch (:func:`_batch_inputs`)."""
    cs, cd, csd, cdd = sk.pos[c.mi], sk.pos[c.li], sk.vel[c.mi], sk.vel[c.li]
    moving = np.bincount(c.req[cdd.any(axis=1)], minlength=n_req) > 0  # per request
    return _CandPaths(cs, cd, csd, cdd, moving)


def _batch_inputs(cp: _CandPaths, bounds: list[int], pairs: list[_Pairs], keys: list[int],
                  batches: list[np.ndarray], p: LatticeParams
                  ) -> tuple[list[CheckItem], Stacked]:  # fmt: skip
    """The check inputs (ego box extents, speeds, lane flags, pairs) of the candidates
    ``batches`` of the requests ``keys``, at once: as _check_setup and _check_inputs_of
    make them per request (:func:`ego_extents` and :func:`ego_in_lane` are elementwise;
    the boxes aligned with the road for a request without lateral motion)."""
    sizes = [bt.size for bt in batches]
    rows = np.concatenate([bt + bounds[b] for b, bt in zip(keys, batches)])
    s, d, s_d, d_d = cp.s[rows], cp.d[rows], cp.s_d[rows], cp.d_d[rows]
    mv = np.repeat(cp.moving[keys], sizes)
    if mv.all() or not mv.any():
        ext = ego_extents(s, d, s_d, d_d, p, not mv.any())
    else:
        ext = (np.empty_like(s), np.empty_like(s), np.empty_like(s), np.empty_like(s))
        for m, aligned in ((mv, False), (~mv, True)):
            for e, part in zip(ext, ego_extents(s[m], d[m], s_d[m], d_d[m], p, aligned)):
                e[m] = part
    lane = [pairs[b].behind.size > 0 for b in keys]  # vehicles starting behind: lane flags
    in_lane = None
    if any(lane):  # (as ego_in_lane: the lane of each request's d now)
        centre = np.array([float(lane_index(cp.d[bounds[b], 0], p.lane_width)) * p.lane_width
                           for b in keys])  # fmt: skip
        in_lane = np.abs(d - np.repeat(centre, sizes)[:, None]) <= (
            0.5 * (p.lane_width - p.ego_width) + p.tolerance)  # fmt: skip
    cut = np.cumsum([0] + sizes).tolist()
    return [((ext[0][a:z], ext[1][a:z], ext[2][a:z], ext[3][a:z]), s_d[a:z],
             in_lane[a:z] if in_lane is not None and ln else None, pairs[b])
            for b, ln, a, z in zip(keys, lane, cut[:-1], cut[1:])], Stacked(ext, s_d, in_lane)  # fmt: skip


def _finish(q: _Prepared, rows: _Rows, li: np.ndarray, mi: np.ndarray, is_follow: np.ndarray,
            n_cand: int, calm: np.ndarray, g: _Grid, p: LatticeParams,
            checks: tuple[_CheckContext, np.ndarray, np.ndarray]) -> PlanResult:  # fmt: skip
    """One request's result from its collision checks (as :func:`plan`): ``checks`` are
    its check context, total costs and which candidates were checked."""
    ctx, total, checked = checks
    n_feasible = int(np.isfinite(total).sum())
    res = _Checked(rows, li, mi, total, is_follow, n_cand, n_feasible,
                   int(checked.sum()) - n_feasible, "ok")  # fmt: skip
    if res.n_feasible == 0:
        res = _braking_stage(res, q.state, q.decision, q.st, calm, ctx, g.t, p)
    if res.n_feasible == 0:
        return _emergency_result(q.actual, res, g.t, p)
    return _cheapest(res, g.t)


def _contexts(preps: Sequence[_Prepared], sc: _Scene, p: LatticeParams
              ) -> tuple[list[_CheckContext], np.ndarray, np.ndarray | None]:  # fmt: skip
    """Every request's check context (:func:`grdf.planning.lattice._check_context`), and
    of all vehicles side by side whether each starts behind its ego and (None: no request
    follows a vehicle) is its reference vehicle; elementwise, the same operations."""
    o, n = sc.others, sc.n_veh
    owner = np.repeat(np.arange(len(preps)), n)
    s0 = np.array([q.state.s for q in preps], dtype=float)[owner]
    # (as starts_behind)
    behind = np.asarray(o.x) - p.rear_overhang + np.asarray(o.length) < s0 - p.rear_overhang
    follows = [q.decision.follow for q in preps]
    exempt = None
    if any(f is not None for f in follows):
        fs, fv = (np.array([np.nan if f is None else getattr(f, a) for f in follows],
                           dtype=float)[owner] for a in ("s", "speed"))  # fmt: skip
        exempt = (np.abs(o.x - fs) <= 1e-6) & (np.abs(o.vx - fv) <= 1e-6)
    lo = np.concatenate([[0], np.cumsum(n)]).tolist()
    ctxs = [_CheckContext(q.st.boxes, behind[lo[b] : lo[b + 1]],
                          None if exempt is None or follows[b] is None
                          else exempt[lo[b] : lo[b + 1]], int(n[b]) == 0, p)
            for b, q in enumerate(preps)]  # fmt: skip
    return ctxs, behind, exempt


def _first_batches(base: np.ndarray, must: np.ndarray, req: np.ndarray, bounds: list[int],
                   p: LatticeParams) -> tuple[list[np.ndarray], list[np.ndarray]]:  # fmt: skip
    """Per request its candidates by base cost, cheapest first (a stable argsort), and its
    first check batch (the ``check_batch`` cheapest and the ``must`` ones), as
    :func:`grdf.planning.lattice._check_setup`: one stable sort by (request, cost)."""
    order = np.lexsort((base, req))  # stable: ties in cost by candidate, as argsort
    lo = np.asarray(bounds[:-1])
    rank = np.empty(base.size, dtype=int)
    rank[order] = np.arange(base.size) - lo[req[order]]
    first = (must | (rank < p.check_batch)).nonzero()[0]
    cut = np.searchsorted(first, bounds).tolist()
    rel_o, rel_f = order - lo[req[order]], first - lo[req[first]]
    return ([rel_o[a:b] for a, b in zip(bounds[:-1], bounds[1:])],
            [rel_f[a:b] for a, b in zip(cut[:-1], cut[1:])])  # fmt: skip


def _all_pairs(preps: Sequence[_Prepared], sc: _Scene, paths: _CandPaths, bounds: list[int],
               flags: tuple[np.ndarray, np.ndarray | None], p: LatticeParams
               ) -> list[_Pairs]:  # fmt: skip
    """The (sample, vehicle) pairs (:func:`grdf.planning.lattice._check_setup`: near pairs,
    then make_pairs) of every request, at once; only those of requests with candidates
    and vehicles are used.  ``flags``: (behind, exempt) of all vehicles (:func:`_contexts`)."""
    n_b = len(preps)
    want = [b for b in range(n_b) if bounds[b + 1] > bounds[b] and sc.n_veh[b] > 0]
    rows = np.concatenate([np.arange(bounds[b], bounds[b + 1]) for b in want] + [[]]).astype(int)
    row_b = np.cumsum([0] + [bounds[b + 1] - bounds[b] for b in want]).tolist()
    s, d, s_d = ((a if rows.size == a.shape[0] else a[rows]) for a in paths[:3])
    owner = np.repeat(np.arange(n_b), sc.n_veh)
    if want:
        k, col, counts = near_pairs_stacked(sc.boxes, owner, s, d, s_d, row_b,
                                            np.array(want), n_b, p)  # fmt: skip
    else:
        k = col = np.zeros(0, dtype=int)
        counts = np.zeros(n_b, dtype=int)
    has_ex = np.array([q.decision.follow is not None for q in preps])
    return make_pairs_stacked(sc.boxes, k, col, counts, sc.n_veh, flags[0], flags[1], has_ex)


Inputs = Callable[[list[int], list[np.ndarray]], tuple[list[CheckItem], Stacked | None]]


def check_rounds(starts: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]],
                 inputs: Inputs, p: LatticeParams
                 ) -> dict[int, tuple[np.ndarray, np.ndarray]]:  # fmt: skip
    """:func:`grdf.planning.lattice._check_loop` of several requests' checks (by key) at
    once, bit for bit: ``starts`` gives each its candidates by base cost, cheapest first,
    its first batch and its base costs; ``inputs(keys, batches)`` the check inputs of the
    batches (and, or None, them side by side).  Round by round, the current batches of
    all requests still checking go through one
    :func:`grdf.planning.checks.collision_terms_batch` call, and their totals, best totals
    and next batches are found for all of them at once (elementwise, minima by
    segments).  Returns each request's (total, checked)."""
    keys = list(starts)
    n = np.array([starts[b][2].size for b in keys], dtype=int)
    lo = np.concatenate([[0], np.cumsum(n)]).astype(int)
    base = np.concatenate([starts[b][2] for b in keys] + [np.zeros(0)])
    order = np.concatenate([starts[b][0] + lo[j] for j, b in enumerate(keys)]
                           + [np.zeros(0, dtype=int)]).astype(int)  # fmt: skip
    seg = np.repeat(np.arange(len(keys)), n)  # request of each position in the orders
    total, checked = np.full(base.size, np.inf), np.zeros(base.size, dtype=bool)
    best, size = np.full(len(keys), np.inf), np.full(len(keys), p.check_batch)
    live = np.array([j for j, b in enumerate(keys) if starts[b][1].size], dtype=int)
    batches = [starts[keys[j]][1] for j in live]
    while live.size:
        items, stacked = inputs([keys[j] for j in live], batches)
        terms = collision_terms_batch(items, p, stacked)
        rows = np.concatenate([bt + lo[j] for j, bt in zip(live, batches)])
        checked[rows] = True
        col, risk, headway = (np.concatenate(t) for t in zip(*terms))
        total[rows] = np.where(col, np.inf, base[rows] + p.w_safety * risk
                               + p.w_headway * headway)  # fmt: skip
        cut = np.cumsum([0] + [bt.size for bt in batches[:-1]])
        m = np.minimum.reduceat(total[rows], cut)  # (as min(best, total[batch].min()))
        best[live] = np.where(m < best[live], m, best[live])
        live, batches = _next_batches(order, seg, lo, checked, base, best, size, live)
    return {b: (total[lo[j] : lo[j + 1]], checked[lo[j] : lo[j + 1]])
            for j, b in enumerate(keys)}  # fmt: skip


def _next_batches(order: np.ndarray, seg: np.ndarray, lo: np.ndarray, checked: np.ndarray,
                  base: np.ndarray, best: np.ndarray, size: np.ndarray, live: np.ndarray
                  ) -> tuple[np.ndarray, list[np.ndarray]]:  # fmt: skip
    """Of the requests ``live``, those whose checks go on (an unchecked candidate whose
    base cost is not >= the best total) and their next batches: the ``size`` (doubled,
    in place) cheapest unchecked, as :func:`grdf.planning.lattice._check_loop`."""
    u = ~checked[order]  # unchecked, position by position in the orders
    cu = np.concatenate([[0], np.cumsum(u)])
    cnt = cu[lo[1:]] - cu[lo[:-1]]  # unchecked of each request
    rank = cu[1:] - 1 - cu[lo[:-1]][seg]  # rank among its request's unchecked (where u)
    first = np.zeros(cnt.size, dtype=int)
    head = (u & (rank == 0)).nonzero()[0]
    first[seg[head]] = order[head]
    on = np.zeros(cnt.size, dtype=bool)
    on[live] = True
    on &= cnt > 0
    on[on] = ~(base[first[on]] >= best[on])
    size[live] *= 2
    pos = (u & on[seg] & (rank < size[seg])).nonzero()[0]
    go = on.nonzero()[0]
    local = order[pos] - lo[seg[pos]]
    parts = np.split(local, np.cumsum(np.bincount(seg[pos], minlength=cnt.size)[go])[:-1])
    return go, parts


def _check_all(preps: Sequence[_Prepared], sc: _Scene, paths: _CandPaths, c: _Cands,
               base: np.ndarray, is_follow: np.ndarray, bounds: list[int], p: LatticeParams
               ) -> list[tuple[_CheckContext, np.ndarray, np.ndarray]]:  # fmt: skip
    """Every request's collision checks, cheapest first (as :func:`plan`): the set-up
    (contexts, near pairs, order, first batch) of all requests at once, then the batches
    of all requests round by round (:func:`check_rounds`)."""
    ctxs, behind, exempt = _contexts(preps, sc, p)
    pairs = _all_pairs(preps, sc, paths, bounds, (behind, exempt), p)
    orders, firsts = _first_batches(base, is_follow, c.req, bounds, p)
    starts = {b: (orders[b], firsts[b], base[bounds[b] : bounds[b + 1]])
              for b, ctx in enumerate(ctxs) if bounds[b + 1] > bounds[b] and not ctx.empty}
    done = check_rounds(starts, functools.partial(_batch_inputs, paths, bounds, pairs, p=p), p)
    out = []
    for b, ctx in enumerate(ctxs):
        lo, hi = bounds[b], bounds[b + 1]
        if b in done:
            total, checked = done[b]
        elif hi == lo:
            total, checked = np.full(0, np.inf), np.zeros(0, dtype=bool)
        else:  # nothing to collide with
            total, checked = base[lo:hi].copy(), np.ones(hi - lo, dtype=bool)
        out.append((ctx, total, checked))
    return out


def cheapest_all(total: np.ndarray, is_follow: np.ndarray, bounds: list[int]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:  # fmt: skip
    """Of the candidates' totals (C,) (inf: collides or unchecked), request by request
    (``bounds`` (B + 1,)): the feasible ones (B,), whether one follows the reference
    vehicle (B,) and (where some are feasible) the first cheapest (B,), a candidate
    index, as :func:`grdf.planning.lattice._cheapest`'s argmin: one stable sort by
    (request, total).  None when a total is NaN (argmin would pick it)."""
    if np.isnan(total).any():
        return None
    fin = np.isfinite(total)
    cum = np.concatenate([[0], np.cumsum(fin)])
    cum_f = np.concatenate([[0], np.cumsum(fin & is_follow)])
    lo, hi = np.asarray(bounds[:-1]), np.asarray(bounds[1:])
    req = np.repeat(np.arange(lo.size), hi - lo)
    order = np.lexsort((total, req))  # ties by candidate: argmin's first minimum
    first = order[np.minimum(lo, max(total.size - 1, 0))] if total.size else lo
    return cum[hi] - cum[lo], cum_f[hi] > cum_f[lo], first


def plan_batch(requests: Sequence[Request], params: LatticeParams | None = None
               ) -> list[PlanResult]:  # fmt: skip
    """Plan every request (state, decision, others) with one set of parameters; the
    results are those of :func:`grdf.planning.lattice.plan` on each, bit for bit."""
    p = DEFAULT_PARAMS if params is None else params_or_default(params, LatticeParams)
    if not requests:
        return []
    g = _grid(tuple(p.horizons), float(p.dt))
    n_h = g.T.size
    preps, scene = _settings(requests, g, p)
    sk = _stack_rows(preps, g)
    calm = _calm(sk.vel, sk.acc, p)  # (R,) row-wise, used for the lateral rows
    c = _admissible(preps, sk, calm, n_h, p)
    base, is_follow = _costs(preps, sk, c, n_h, p)
    paths = _paths(sk, c, len(preps))
    bounds = np.searchsorted(c.req, np.arange(len(preps) + 1)).tolist()
    checks = _check_all(preps, scene, paths, c, base, is_follow, bounds, p)
    best = cheapest_all(np.concatenate([chk[1] for chk in checks]), is_follow, bounds)
    out = []
    for b, q in enumerate(preps):
        lo, hi, o = bounds[b], bounds[b + 1], sk.off[b]
        if best is not None and best[0][b]:  # (as _cheapest)
            k, lb, mb = best[2][b], c.li[best[2][b]], c.mi[best[2][b]]
            out.append(PlanResult(g.t, sk.pos[mb], sk.vel[mb], sk.acc[mb], sk.pos[lb],
                                  sk.vel[lb], sk.acc[lb], float(checks[b][1][k - lo]), False,
                                  "ok", c.n_cand[b], int(best[0][b]), bool(best[1][b])))
            continue
        rows = sk.rows(b, n_h)
        out.append(_finish(q, rows, c.li[lo:hi] - o, c.mi[lo:hi] - o, is_follow[lo:hi],
                           c.n_cand[b], calm[o : o + rows.n_lat], g, p, checks[b]))
    return out
