"""Longitudinal end states of several plan requests at once (for :mod:`grdf.planning.batch`).

:func:`longitudinal_targets_batch` is :func:`grdf.planning.lattice._longitudinal_targets`
of every request, bit for bit: velocity keeping (Werling 2010's quartics to end speeds
around the reference), following the reference vehicle, following each lateral target
lane's leader and stopping (quintics).  The arithmetic is elementwise per vehicle or per
request (the same IEEE operations as the scalar form) and the lane leader's choice an
argmin over each request's own vehicles (padded with +inf, which never wins: a lane has
a leader only if one of its vehicles is a candidate, and their end positions are finite),
so a request's end states do not depend on the requests planned with it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from grdf.planning.lattice import _EndStates, velocity_keeping_samples
from grdf.planning.prediction import Boxes
from grdf.planning.types import Decision, FrenetState, LatticeParams


class TargetInputs(NamedTuple):
    """What the end states of B requests depend on (predictions side by side)."""

    states: Sequence[FrenetState]  # (B,) start states of the candidates
    decisions: Sequence[Decision]  # (B,)
    n_veh: Sequence[int]  # (B,) vehicles (without followers) of each request
    x: np.ndarray  # [m] (N,) their rear-axle positions now, request by request
    pred: tuple[np.ndarray, np.ndarray, np.ndarray]  # (pos, vel, acc) (K, columns)
    bounds: Sequence[int]  # (B + 1,) prediction columns of each request: vehicles, target
    boxes: Sequence[Boxes]  # (B,) predicted boxes of each request's vehicles
    centres: Sequence[np.ndarray]  # (B,) lateral target lines (1 or 2, sorted)


def velocity_keeping_batch(states: Sequence[FrenetState], decisions: Sequence[Decision],
                           h_idx: np.ndarray, p: LatticeParams) -> list[np.ndarray]:  # fmt: skip
    """End speeds (H, Q_b) of every request's velocity-keeping quartics (as
    :func:`grdf.planning.lattice._velocity_keeping_ends`), views of one array."""
    n_h = h_idx.size
    T = h_idx * p.dt
    t_min = float(T.min())
    cols: list[tuple[int, int]] = []  # (first column, columns) per request
    const_c: list[int] = []
    const_v: list[float] = []
    ups: list[tuple[int, int]] = []  # (column, request)
    downs: list[tuple[int, int]] = []
    n = 0
    for b, (state, decision) in enumerate(zip(states, decisions)):
        samples, up, down = velocity_keeping_samples(state, decision, t_min, p)
        const_c.extend(range(n, n + len(samples)))
        const_v.extend(samples)
        m = n + len(samples)
        if up:
            ups.append((m, b))
            m += 1
        if down:
            downs.append((m, b))
            m += 1
        cols.append((n, m - n))
        n = m
    vk = np.empty((n_h, n))
    vk[:, const_c] = np.array(const_v, dtype=float)
    v0 = np.array([min(max(s.s_d, 0.0), p.max_speed) for s in states], dtype=float)
    if ups:
        c, r = np.array(ups).T
        vk[:, c] = np.minimum(v0[r][:, None] + p.reach_fraction * p.max_accel * T,
                              p.max_speed).T  # fmt: skip
    if downs:
        c, r = np.array(downs).T
        vk[:, c] = np.maximum(v0[r][:, None] - p.reach_fraction * p.max_decel * T, 0.0).T
    return [vk[:, c0 : c0 + m] for c0, m in cols]


class _Leaders(NamedTuple):
    """Lane leaders of every request: per lateral target z (0, 1) the chosen vehicle (of
    all requests' vehicles) per horizon (H, B) and whether the lane has one (B,)."""

    veh: tuple[np.ndarray, np.ndarray]
    has: tuple[np.ndarray, np.ndarray]


def _lane_leaders(inp: TargetInputs, s_end: np.ndarray, p: LatticeParams) -> _Leaders:
    """The leader of each request's lateral target lanes per horizon (as
    :func:`grdf.planning.lattice._lane_leader_ends`): the vehicle ahead whose box enters the
    lane's corridor at any time with the smallest end position ``s_end`` (H, N)."""
    n_b, n_h = len(inp.states), s_end.shape[0]
    n = np.asarray(inp.n_veh, dtype=int)
    n_all = int(n.sum())
    owner = np.repeat(np.arange(n_b), n)
    pad = 0.5 * p.ego_width + p.margin_lat
    cy = np.concatenate([b.cy for b in inp.boxes], axis=1)
    hy = np.concatenate([np.broadcast_to(b.hy, b.cy.shape) for b in inp.boxes], axis=1)
    y_lo = (cy - hy).min(axis=0) - pad  # (N,)
    y_hi = (cy + hy).max(axis=0) + pad
    ahead = inp.x > np.array([s.s for s in inp.states], dtype=float)[owner]
    first = np.concatenate([[0], np.cumsum(n)[:-1]]).astype(int)
    local = np.arange(int(n.max()))
    slot = np.where(local[None, :] < n[:, None], first[:, None] + local[None, :], n_all)
    veh, has = [], []
    for z in (0, 1):
        c = np.array([cs[z] if cs.size > z else np.nan for cs in inp.centres])[owner]
        cand = (y_lo < c) & (y_hi > c) & ahead  # (N,) (NaN: no such lane, False)
        masked = np.concatenate([np.where(cand[None, :], s_end, np.inf),
                                 np.full((n_h, 1), np.inf)], axis=1)  # fmt: skip
        j = masked[:, slot].argmin(axis=2)  # (H, B) first minimum, as argmin per request
        veh.append(np.minimum(first[None, :] + j, n_all - 1))
        has.append(np.asarray(np.concatenate([cand, [False]])[slot].any(axis=1)))
    return _Leaders((veh[0], veh[1]), (has[0], has[1]))


def _gap(decision: Decision) -> float:
    """The desired gap to the decision's reference vehicle (there is one)."""
    assert decision.follow is not None
    return float(decision.follow.gap)


def _end_columns(inp: TargetInputs, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                 s_end: np.ndarray, veh_col: np.ndarray, p: LatticeParams
                 ) -> tuple[list[tuple[np.ndarray, np.ndarray, np.ndarray]], np.ndarray]:  # fmt: skip
    """Quintic end columns (s1, v1, a1) (H, P_b) of every request (reference vehicle,
    lane leaders, stop, in that order) and the lane leaders' speeds (B, 2) at the longest
    horizon (NaN: none)."""
    n_b, n_h = len(inp.states), pos.shape[0]
    hh = np.arange(n_h)[:, None]
    src: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    parts: list[list[np.ndarray]] = [[] for _ in range(n_b)]  # source columns per request
    width = 0

    def add(cols: tuple[np.ndarray, np.ndarray, np.ndarray], owners: list[int], per: int
            ) -> None:  # fmt: skip
        """Append one kind's end columns, ``per`` of each of ``owners``' requests."""
        nonlocal width
        src.append(cols)
        for i, b in enumerate(owners):
            parts[b].append(width + i * per + np.arange(per))
        width += per * len(owners)

    fb = [b for b, d in enumerate(inp.decisions) if d.follow is not None]
    if fb:
        offs = np.asarray(p.follow_gap_offsets)
        g = len(p.follow_gap_offsets)
        fcol = np.asarray(inp.bounds)[np.array(fb) + 1] - 1  # the targets' columns
        gap = np.array([_gap(inp.decisions[b]) for b in fb], dtype=float)
        add((((pos[:, fcol] - gap)[:, :, None] + offs).reshape(n_h, -1),
             np.repeat(vel[:, fcol], g, axis=1), np.repeat(acc[:, fcol], g, axis=1)), fb, g)
    lead_v = np.full((n_b, 2), np.nan)
    if veh_col.size:
        ld = _lane_leaders(inp, s_end, p)
        dup = ld.has[0] & (ld.veh[0] == ld.veh[1]).all(axis=0)
        for z in (0, 1):
            lead_v[ld.has[z], z] = vel[-1, veh_col[ld.veh[z][-1, ld.has[z]]]]
            use = (ld.has[z] & ~dup) if z else ld.has[z]
            v = ld.veh[z][:, use]
            add((s_end[hh, v], vel[hh, veh_col[v]], acc[hh, veh_col[v]]),
                use.nonzero()[0].tolist(), 1)
    sb = [b for b, d in enumerate(inp.decisions) if d.stop_s is not None]
    if sb:
        stop = np.array([float(inp.decisions[b].stop_s) for b in sb])  # type: ignore[arg-type]
        zero = np.zeros((n_h, len(sb)))
        add((np.broadcast_to(stop, (n_h, len(sb))), zero, zero), sb, 1)
    if not src:
        e = np.zeros((n_h, 0))
        return [(e, e, e)] * n_b, lead_v
    s1, v1, a1 = (np.concatenate(c, axis=1) for c in zip(*src))
    order = np.concatenate([np.zeros(0, dtype=int)] + [c for q in parts for c in q])
    s1, v1, a1 = s1[:, order], v1[:, order], a1[:, order]
    out, c0 = [], 0
    for q in parts:
        m = sum(c.size for c in q)
        out.append((s1[:, c0 : c0 + m], v1[:, c0 : c0 + m], a1[:, c0 : c0 + m]))
        c0 += m
    return out, lead_v


def longitudinal_targets_batch(inp: TargetInputs, h_idx: np.ndarray, p: LatticeParams
                               ) -> list[_EndStates]:  # fmt: skip
    """:func:`grdf.planning.lattice._longitudinal_targets` of every request, bit for bit."""
    vk = velocity_keeping_batch(inp.states, inp.decisions, h_idx, p)
    pos, vel, acc = (a[h_idx] for a in inp.pred)  # (H, columns)
    n = np.asarray(inp.n_veh, dtype=int)
    first = np.concatenate([[0], np.cumsum(n)[:-1]]).astype(int)
    veh_col = (np.repeat(np.asarray(inp.bounds[:-1], dtype=int) - first, n)
               + np.arange(int(n.sum())))  # fmt: skip
    # (as _lane_leader_ends: the time-gap distance behind each vehicle)
    s_end = (pos[:, veh_col] - p.ego_length - p.obstacle_gap
             - p.obstacle_time_gap * vel[:, veh_col])  # fmt: skip
    ends, lead_v = _end_columns(inp, pos, vel, acc, s_end, veh_col, p)
    return [_EndStates(v, s1, v1, a1, lead_v[b, : inp.centres[b].size])
            for b, (v, (s1, v1, a1)) in enumerate(zip(vk, ends))]  # fmt: skip
