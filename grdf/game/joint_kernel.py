"""The joint prediction of :func:`grdf.game.prediction.predict_joint` as one compiled loop.

:func:`joint_loop` does, element by element, what the NumPy steps of
``predict_joint_numpy`` do on whole arrays: the rows' references and lateral overlaps, the
following law integrated step by step (CACC to the reference, capped behind overlapping
members, IDM's interaction term behind the nearest overlapping other vehicle, clipped to the
actuator limits), then the nearest member in the way at every step.  Every arithmetic step
is the same IEEE operation on the same operands in the same order, and no sum is formed (the
reductions are minima and first-minimum searches, whose results do not depend on order), so
the results are the same doubles bit for bit: ``tests/game/test_joint_kernel.py`` checks that
on random scenes, and ``benchmarks/game_digest.py`` / ``loop_digest.py`` on whole episodes.

Compiled by :func:`grdf.jit.compiled`; without numba ``predict_joint`` runs its NumPy
steps.  The module is imported on the first prediction, not with :mod:`grdf.game`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from grdf.jit import compiled

if TYPE_CHECKING:
    from grdf.game.prediction import PredictionParams

__all__ = ["joint_loop", "kernel_constants"]


def kernel_constants(p: PredictionParams, half: float, length: float) -> np.ndarray:
    """(17,) the constants of :func:`joint_loop` for PredictionParams ``p``, the members'
    half width and body length [m]: the same doubles ``predict_joint_numpy`` uses."""
    return np.array([half, length, p.lat_margin, p.follow_range, p.d_target, p.k_gap, p.k_rel,
                     1.0 / p.cruise_speed, p.idm_accel, p.idm_jam, p.idm_time_gap,
                     1.0 / (2.0 * math.sqrt(p.idm_accel * p.idm_decel)), 0.1, -p.max_decel,
                     p.max_accel, p.dt, 0.5 * p.dt], dtype=np.float64)  # fmt: skip


@compiled
def _references(lanes: np.ndarray, x0: np.ndarray, follow_range: float) -> np.ndarray:
    """(A, n) nearest member ahead within ``follow_range`` with the same target lane, -1 none
    (:func:`grdf.game.prediction.references`)."""
    a_rows, n = lanes.shape
    ref = np.full((a_rows, n), -1, dtype=np.int64)
    for a in range(a_rows):
        for i in range(n):
            best = np.inf
            for j in range(n):
                dx = x0[j] - x0[i]
                if dx > 0.0 and dx <= follow_range and lanes[a, i] == lanes[a, j] and dx < best:
                    best = dx
                    ref[a, i] = j
    return ref


@compiled
def joint_loop(ys: np.ndarray, lanes: np.ndarray, x0: np.ndarray, v0: np.ndarray,
               ox: np.ndarray, oy: np.ndarray, ovx: np.ndarray, o_half: np.ndarray,
               c: np.ndarray, steps: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, v, gap, closing, front_member) (K+1, A, n) and the references (A, n) of the rows.

    ``ys`` (K+1, A, n) the rows' lateral paths, ``lanes`` (A, n) their target lanes, ``x0``,
    ``v0`` (n,) the members' positions and speeds (>= 0) now; ``ox``, ``oy``, ``ovx``
    (K+1, M) the other vehicles' predictions, ``o_half`` (M,) their half widths plus the
    members' half width (the lateral overlap threshold without the margin); ``c`` the
    constants in the order of :func:`kernel_constants`.
    """
    half, length, lat_margin, follow_range, dt, half_dt = c[0], c[1], c[2], c[3], c[15], c[16]
    k1, a_rows, n = ys.shape
    ref = _references(lanes, x0, follow_range)
    over_o, over_m, any_o, any_cap = _overlaps(ys, oy, o_half, ref, half, lat_margin)
    xs = np.empty((k1, a_rows, n))
    vs = np.empty((k1, a_rows, n))
    d_o = np.full((k1, a_rows, n), np.inf)  # no other vehicle in the way: inf
    v_o = np.zeros((k1, a_rows, n))  # (its speed never enters then)
    for a in range(a_rows):
        xs[0, a] = x0
        vs[0, a] = v0
    cacc = np.empty(n)
    for k in range(k1):
        if any_o[k]:
            _nearest_others(k, xs, ox, ovx, over_o, d_o, v_o)
        if k == steps:
            break
        for a in range(a_rows):
            for i in range(n):
                v = vs[k, a, i]
                goal = _following(xs[k, a], vs[k, a], i, ref[a, i], over_m[k, a, i],
                                  any_cap[k], any_o[k], d_o[k, a, i], v_o[k, a, i], c, cacc)
                v_new = v + goal * dt
                v_new = v_new if v_new >= 0.0 else 0.0
                vs[k + 1, a, i] = v_new
                xs[k + 1, a, i] = xs[k, a, i] + (v + v_new) * half_dt  # exact for constant a
    gap_out, close, front = _nearest_members(xs, vs, over_m, d_o, v_o, length)
    return xs, vs, gap_out, close, front, ref


@compiled
def _following(x: np.ndarray, v: np.ndarray, i: int, rc: int, over: np.ndarray,
               capped: bool, other: bool, d_o: float, v_o: float, c: np.ndarray,
               cacc: np.ndarray) -> float:
    """Acceleration of member ``i`` of a row (``x``, ``v`` (n,) its members now) by the
    following law: CACC to its reference ``rc`` (-1: IDM's free road), capped behind the
    members it overlaps (``over`` (n,)) when ``capped``, and by IDM's interaction term behind
    the nearest other vehicle in the way (rear axles ``d_o`` apart, speed ``v_o``) when
    ``other``, clipped to the actuator limits.  ``cacc`` (n,): scratch space."""
    (length, d_target, k_gap, k_rel, inv_cruise, idm_accel, idm_jam, idm_time_gap, c_int,
     min_gap, neg_max_decel, max_accel) = (c[1], c[4], c[5], c[6], c[7], c[8], c[9], c[10],
                                           c[11], c[12], c[13], c[14])  # fmt: skip
    xi, vi = x[i], v[i]
    for j in range(x.size):  # the CACC law to every member
        spacing = (x[j] - xi) - d_target
        if k_gap != 1.0:
            spacing = spacing * k_gap
        cacc[j] = (v[j] - vi) * k_rel + spacing
    r = vi * inv_cruise  # IDM's free-road term, delta = 4
    r = r * r
    free = (1.0 - r * r) * idm_accel
    goal = ((cacc[max(rc, 0)] - free) * (1.0 if rc >= 0 else 0.0)) + free
    if capped:
        cap = np.inf
        for j in range(x.size):
            if over[j] and rc != j and x[j] - xi > 0.0 and cacc[j] < cap:
                cap = cacc[j]
        goal = goal if goal <= cap else cap
    if other:
        q = max((((vi - v_o) * c_int) + idm_time_gap) * vi, 0.0) + idm_jam
        gap = d_o - length
        q = q / (gap if gap >= min_gap else min_gap)
        q = (1.0 - q * q) * idm_accel
        goal = goal if goal <= q else q
    else:
        goal = goal if goal <= idm_accel else idm_accel
    goal = goal if goal >= neg_max_decel else neg_max_decel
    return goal if goal <= max_accel else max_accel


@compiled
def _overlaps(ys: np.ndarray, oy: np.ndarray, o_half: np.ndarray, ref: np.ndarray,
              half: float, lat_margin: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lateral overlaps with the others (K+1, A, n, M) and the other members (K+1, A, n, n),
    and per step whether any CAV overlaps another vehicle, and a member not its reference."""
    k1, a_rows, n = ys.shape
    m_count = oy.shape[1]
    over_o = np.zeros((k1, a_rows, n, m_count), dtype=np.bool_)
    over_m = np.zeros((k1, a_rows, n, n), dtype=np.bool_)
    any_o = np.zeros(k1, dtype=np.bool_)
    any_cap = np.zeros(k1, dtype=np.bool_)
    lim_m = 2.0 * half + lat_margin
    for k in range(k1):
        for a in range(a_rows):
            for i in range(n):
                y = ys[k, a, i]
                for m in range(m_count):
                    if abs(y - oy[k, m]) < o_half[m] + lat_margin:
                        over_o[k, a, i, m] = True
                        any_o[k] = True
                for j in range(n):
                    if j != i and abs(y - ys[k, a, j]) < lim_m:
                        over_m[k, a, i, j] = True
                        if ref[a, i] != j:
                            any_cap[k] = True
    return over_o, over_m, any_o, any_cap


@compiled
def _nearest_others(k: int, xs: np.ndarray, ox: np.ndarray, ovx: np.ndarray,
                    over_o: np.ndarray, d_o: np.ndarray, v_o: np.ndarray) -> None:
    """Rear-axle distance to, and speed of, the nearest overlapping other vehicle ahead at
    step ``k`` (inf and the first vehicle's speed when none), into ``d_o``, ``v_o``."""
    _, a_rows, n = xs.shape
    for a in range(a_rows):
        for i in range(n):
            x = xs[k, a, i]
            best = np.inf
            first = 0
            for m in range(ox.shape[1]):
                g = ox[k, m] - x if over_o[k, a, i, m] else np.inf
                if g > 0.0 and g < best:
                    best = g
                    first = m
            d_o[k, a, i] = best
            v_o[k, a, i] = ovx[k, first]


@compiled
def _nearest_members(xs: np.ndarray, vs: np.ndarray, over_m: np.ndarray, d_o: np.ndarray,
                     v_o: np.ndarray, length: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bumper gap to the nearest vehicle in the way, own speed minus its speed, and whether
    it is a member (K+1, A, n), from the nearest member ahead and ``d_o``, ``v_o``."""
    k1, a_rows, n = xs.shape
    gap = np.empty((k1, a_rows, n))
    close = np.empty((k1, a_rows, n))
    front = np.zeros((k1, a_rows, n), dtype=np.bool_)
    for k in range(k1):
        for a in range(a_rows):
            for i in range(n):
                best = np.inf
                first = 0
                for j in range(n):
                    dx = xs[k, a, j] - xs[k, a, i]
                    if over_m[k, a, i, j] and dx > 0.0 and dx < best:
                        best = dx
                        first = j
                member_first = best <= d_o[k, a, i]
                close[k, a, i] = vs[k, a, i] - (vs[k, a, first] if member_first else v_o[k, a, i])
                gap[k, a, i] = (best if member_first else d_o[k, a, i]) - length
                front[k, a, i] = member_first and best < np.inf
    return gap, close, front
