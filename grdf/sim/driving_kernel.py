"""The simulator's neighbour queries and IDM pair terms as compiled loops.

:func:`neighbours_loop` is :func:`grdf.sim.neighbours.neighbours_in_lane`'s query (two
binary searches per query on the sorted lane keys, NumPy's ``searchsorted`` rules, NaN
last); :func:`pair_loop` is :func:`grdf.sim.drivers.pair_terms` (the IDM acceleration of
each (ego, front) pair with the given driver's constants, and the pair's bumper gap).
Every value is the same IEEE operation on the same operands in the same order as the
NumPy steps: ``np.maximum(a, b)`` returns ``b`` when the two are equal, ``np.square`` is
``x * x``, ``np.power``, ``sqrt`` and ``cos`` are the C library's as NumPy's are here
(checked on 2,000,000 arguments each), and nothing is summed, so the results are the same
doubles (``tests/sim/test_driving_kernel.py``; ``benchmarks/loop_digest.py`` on whole
episodes).
"""

from __future__ import annotations

import math

import numpy as np

from grdf.jit import compiled

__all__ = ["neighbours_loop", "pair_loop"]

LANE_KEY = 1.0e7  # [m] grdf.sim.neighbours.LANE_KEY
NOT_ZERO_EPS = 1e-2  # grdf.sim.idm.NOT_ZERO_EPS
NONE = -1


@compiled
def _less(a: float, b: float) -> bool:
    """NumPy's sort order of doubles: NaN after everything."""
    return a < b or (b != b and a == a)


@compiled
def _search(keys: np.ndarray, q: float, right: bool) -> int:
    """``np.searchsorted(keys, q, side)``: the first index whose key is not below ``q``
    (left) or above it (right)."""
    lo, hi = 0, keys.size
    while lo < hi:
        mid = (lo + hi) >> 1
        if (not _less(q, keys[mid])) if right else _less(keys[mid], q):
            lo = mid + 1
        else:
            hi = mid
    return lo


@compiled
def neighbours_loop(keys: np.ndarray, vehicle: np.ndarray, key_lane: np.ndarray,
                    member: np.ndarray, group: np.ndarray, lane: np.ndarray,
                    query: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Front and rear vehicle of each ``query`` on lane ``lane`` (``NONE``: none, or a lane
    out of range); ``group`` the road of every vehicle (empty: one road)."""
    n_lanes, m = member.shape[0], keys.size
    front = np.full(query.size, NONE, dtype=np.int64)
    rear = np.full(query.size, NONE, dtype=np.int64)
    for k in range(query.size):
        ln, qv = lane[k], query[k]
        if ln < 0 or ln >= n_lanes or m == 0:
            continue
        is_member = member[ln, qv]
        if group.size:
            ln = group[qv] * n_lanes + ln
        q = ln * LANE_KEY + x[qv]
        left = _search(keys, q, False)
        pos_f = _search(keys, q, True) if is_member else left
        if pos_f < m and key_lane[pos_f] == ln:
            front[k] = vehicle[pos_f]
        if left - 1 >= 0 and key_lane[left - 1] == ln:
            rear[k] = vehicle[left - 1]
    return front, rear


@compiled
def _maximum(a: float, b: float) -> float:
    """``np.maximum`` of two doubles: ``b`` when equal, NaN when either is NaN."""
    return a if (a > b or a != a) else b


@compiled
def _idm(speed: float, target: float, gap: float, dv: float, has_front: bool,
         p: np.ndarray, j: int) -> float:
    """:func:`grdf.sim.idm.idm_acceleration` of one pair with the constants ``p[:, j]``
    (rows a, -b, s0, T, delta, gap offset)."""
    a_max, a_min, s0, t_h, delta, c_off = p[0, j], p[1, j], p[2, j], p[3, j], p[4, j], p[5, j]
    free = a_max * (1.0 - (_maximum(speed, 0.0) / _maximum(abs(target), NOT_ZERO_EPS)) ** delta)
    if not has_front:
        return free - 0.0
    ab = -a_max * a_min
    headway = speed * t_h
    closing = speed * dv / (2.0 * math.sqrt(ab))
    if c_off == 0.0:
        s_star = s0 + _maximum(headway + closing, 0.0)
    else:
        s_star = s0 + headway + closing
    ratio = (s_star + c_off) / _maximum(abs(gap + c_off), NOT_ZERO_EPS)
    return free - a_max * (ratio * ratio)


@compiled
def pair_loop(ego: np.ndarray, front: np.ndarray, state: tuple[np.ndarray, np.ndarray,
                                                                np.ndarray, np.ndarray,
                                                                np.ndarray],
              p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(k, n) IDM accelerations and bumper gaps of the pairs ``ego`` behind ``front``
    ((k, n) slots, ``NONE`` for none), column j judged with the constants ``p[:, j]``;
    ``state`` the slots' speed, heading, target speed, body-centre x and length."""
    speed, heading, target, xc, length = state
    acc = np.empty(ego.shape)
    gap = np.empty(ego.shape)
    for r in range(ego.shape[0]):
        for j in range(ego.shape[1]):
            e, f = max(ego[r, j], 0), max(front[r, j], 0)
            dv = speed[e] - speed[f] * math.cos(heading[f] - heading[e])
            g = xc[f] - xc[e] - 0.5 * (length[f] + length[e])
            gap[r, j] = g
            a = _idm(speed[e], target[e], g, dv, front[r, j] != NONE, p, j)
            acc[r, j] = a if ego[r, j] != NONE else 0.0
    return acc, gap
