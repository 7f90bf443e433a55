"""Several lattice plans at once: :func:`plan_batch`, bit for bit :func:`plan` per request.

The execution layer plans every CAV of a platoon at the same instant.  One
:func:`grdf.planning.lattice.plan` call spends most of its time in the overhead of a few
hundred NumPy calls on small arrays (~50-100 trajectory rows of 41 samples), so
:func:`plan_batch` stacks the requests' trajectory rows into one array and runs the
row-wise stages once for all of them: the polynomial coefficients (Werling 2010, the
quintic / quartic boundary-value solutions of :mod:`grdf.planning.polynomials`), their
evaluation on the grid, the dynamic stability checker, the combined (lateral) limits, the
road check and the cost without the collision terms.  Setting (predictions, end states)
and the collision checks, cheapest first, stay per request.

Bit for bit: every batched stage is elementwise or reduces along a row's own samples, so
a row's numbers do not depend on the rows stacked with it; a request's scalars
(its start state, reference speed, ...) become per-row columns with the same IEEE
operations.  ``tests/planning/test_batch.py`` and ``benchmarks/planner_digest.py
--cross-check`` compare the results with :func:`plan`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from grdf.planning.checks import dynamics_ok, lateral_dynamics_ok
from grdf.planning.lattice import (
    _base_cost_to,
    _braking_stage,
    _calm,
    _cheapest,
    _check_candidates,
    _check_context,
    _check_inputs,
    _Checked,
    _combinations,
    _emergency_result,
    _evaluate_rows,
    _Grid,
    _grid,
    _jerk2,
    _quartic_into,
    _quintic_into,
    _Rows,
    _Setting,
    _setting,
    _start_states,
    overshoot,
)
from grdf.planning.types import (
    DEFAULT_PARAMS,
    Decision,
    FrenetState,
    LatticeParams,
    PlanResult,
    Surroundings,
)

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


def _prepare(req: Request, g: _Grid, p: LatticeParams) -> _Prepared:
    """Checks, start states and setting of one request (as :func:`plan`)."""
    state, decision, others = req
    _check_inputs(state, decision, others)
    state, actual = _start_states(state, p)
    return _Prepared(state, actual, decision, _setting(state, decision, others, g, p))


def _layout(preps: Sequence[_Prepared], n_h: int) -> tuple[list[int], list[int], list[int]]:
    """Row offsets (B + 1,), lateral and longitudinal rows per horizon of each request."""
    n_l = [int(q.st.lat_d.size) for q in preps]
    n_m = [int(q.st.ends.s1.shape[1] + q.st.ends.vk_v.shape[1]) for q in preps]
    off = [0]
    for lb, mb in zip(n_l, n_m):
        off.append(off[-1] + n_h * (lb + mb))
    return off, n_l, n_m


def _coefficients(preps: Sequence[_Prepared], g: _Grid, off: list[int], n_l: list[int],
                  n_m: list[int]) -> tuple[np.ndarray, ...]:  # fmt: skip
    """Coefficients (R, 6), horizon index (R,), start and end values (R,) of every row: the lateral quintics and the
    longitudinal quintics of all requests in one :func:`_quintic_into`, the quartics in one
    :func:`_quartic_into` (as :func:`grdf.planning.lattice._sample_rows` per request)."""
    n_h, T = g.T.size, g.T
    hh = np.arange(n_h)
    q_rows, q_len, q_start, q_end, q_T = [], [], [], [], []
    v_rows, v_len, v_start, v_end, v_T = [], [], [], [], []
    rows_h = []
    for b, q in enumerate(preps):
        s, e = q.state, q.st.ends
        n_lat, n_q, n_v = n_h * n_l[b], e.s1.shape[1], e.vk_v.shape[1]
        base = off[b] + n_lat + hh[:, None] * n_m[b]  # first longitudinal row per horizon
        q_rows += [np.arange(off[b], off[b] + n_lat), (base + np.arange(n_q)).ravel()]
        q_len += [n_lat, n_h * n_q]
        q_start += [(s.d, s.d_d, s.d_dd), (s.s, s.s_d, s.s_dd)]
        q_end += [(np.tile(q.st.lat_d, n_h), 0.0, 0.0), (e.s1.ravel(), e.v1.ravel(),
                                                          e.a1.ravel())]  # fmt: skip
        q_T += [np.repeat(T, n_l[b]), np.repeat(T, n_q)]
        v_rows.append((base + n_q + np.arange(n_v)).ravel())
        v_len.append(n_h * n_v)
        v_start.append((s.s, s.s_d, s.s_dd))
        v_end.append(e.vk_v.ravel())
        v_T.append(np.repeat(T, n_v))
        rows_h += [np.repeat(hh, n_l[b]), np.repeat(hh, n_m[b])]
    coeffs = np.empty((off[-1], 6))
    quint = np.empty((sum(q_len), 6))
    s0, v0, a0 = (np.repeat(np.array(c, dtype=float), q_len) for c in zip(*q_start))
    s1, v1, a1 = (np.concatenate([np.broadcast_to(np.asarray(x, dtype=float), (n,))
                                  for x, n in zip(c, q_len)]) for c in zip(*q_end))  # fmt: skip
    _quintic_into(quint, s0, v0, a0, s1, v1, a1, np.concatenate(q_T))
    q_idx = np.concatenate(q_rows)
    coeffs[q_idx] = quint
    start, end = np.zeros(off[-1]), np.zeros(off[-1])
    start[q_idx], end[q_idx] = s0, s1
    quart = np.empty((sum(v_len), 6))
    s0, v0, a0 = (np.repeat(np.array(c, dtype=float), v_len) for c in zip(*v_start))
    _quartic_into(quart, s0, v0, a0, np.concatenate(v_end), np.concatenate(v_T))
    coeffs[np.concatenate(v_rows)] = quart
    return coeffs, np.concatenate(rows_h), start, end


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


def _admissible(preps: Sequence[_Prepared], sk: _Stack, calm: np.ndarray, n_h: int,
                p: LatticeParams) -> _Cands:  # fmt: skip
    """The checks that need no other vehicle (as :func:`plan`: longitudinal limits and stop
    wall, combinations, combined lateral limits, road edges), for all requests at once."""
    dyn = dynamics_ok(sk.vel, sk.acc, sk.jerk, p)  # (R,) row-wise, the lateral rows unused
    lis, mis, n_cand = [], [], []
    for b, q in enumerate(preps):
        rows = sk.rows(b, n_h)
        lon_ok = dyn[sk.off[b] + rows.n_lat : sk.off[b + 1]]
        if q.decision.stop_s is not None:  # the stop position is a virtual wall
            lon_ok = lon_ok & (rows.pos[rows.n_lat:, -1] <= float(q.decision.stop_s)
                               + p.tolerance)  # fmt: skip
        li, mi, n = _combinations(rows, lon_ok)
        lis.append(li + sk.off[b])
        mis.append(mi + sk.off[b])
        n_cand.append(n)
    li, mi = np.concatenate(lis), np.concatenate(mis)
    req = np.repeat(np.arange(len(preps)), [x.size for x in lis])
    chk = np.flatnonzero(~calm[li])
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


def _finish(q: _Prepared, rows: _Rows, li: np.ndarray, mi: np.ndarray, base: np.ndarray,
            is_follow: np.ndarray, n_cand: int, calm: np.ndarray, g: _Grid,
            p: LatticeParams) -> PlanResult:  # fmt: skip
    """One request's collision checks, cheapest first, and its result (as :func:`plan`)."""
    ctx = _check_context(q.state, q.decision, q.st, p)
    total, checked = _check_candidates(rows.pos, rows.vel, li, mi, base, is_follow, ctx)
    n_feasible = int(np.isfinite(total).sum())
    res = _Checked(rows, li, mi, total, is_follow, n_cand, n_feasible,
                   int(checked.sum()) - n_feasible, "ok")  # fmt: skip
    if res.n_feasible == 0:
        res = _braking_stage(res, q.state, q.decision, q.st, calm, ctx, g.t, p)
    if res.n_feasible == 0:
        return _emergency_result(q.actual, res, g.t, p)
    return _cheapest(res, g.t)


def plan_batch(requests: Sequence[Request], params: LatticeParams | None = None
               ) -> list[PlanResult]:  # fmt: skip
    """Plan every request (state, decision, others) with one set of parameters; the
    results are those of :func:`grdf.planning.lattice.plan` on each, bit for bit."""
    p = params if params is not None else DEFAULT_PARAMS
    if not requests:
        return []
    g = _grid(tuple(p.horizons), float(p.dt))
    n_h = g.T.size
    preps = [_prepare(r, g, p) for r in requests]
    sk = _stack_rows(preps, g)
    calm = _calm(sk.vel, sk.acc, p)  # (R,) row-wise, used for the lateral rows
    c = _admissible(preps, sk, calm, n_h, p)
    base, is_follow = _costs(preps, sk, c, n_h, p)
    bounds = np.searchsorted(c.req, np.arange(len(preps) + 1)).tolist()
    out = []
    for b, q in enumerate(preps):
        lo, hi, o = bounds[b], bounds[b + 1], sk.off[b]
        rows = sk.rows(b, n_h)
        out.append(_finish(q, rows, c.li[lo:hi] - o, c.mi[lo:hi] - o, base[lo:hi],
                           is_follow[lo:hi], c.n_cand[b], calm[o : o + rows.n_lat], g, p))
    return out
