"""The collision terms of several planner checks (``grdf.planning.checks._terms_flat``) as
one compiled loop.

For every check, every candidate and every (sample, vehicle) pair, :func:`collision_loop`
computes the bumper gap and the lateral clearance of the ego's box to the vehicle's, then
per candidate the collision flag (the approach and terminal-safety checks), the risk term
and the headway shortfall per sample, as ``_terms_flat_numpy`` does on the flat array of
all entries.  Each value is the same IEEE operation on the same operands in the same order;
the reductions are minima and "any" (exact in any order); the headway's sum of squares
stays NumPy's (``np.einsum`` per check, as before), so every result is the same double
(``tests/planning/test_checks_kernel.py``; ``benchmarks/planner_digest.py`` and
``loop_digest.py`` on whole episodes).  Compiled by :func:`grdf.jit.compiled`.
"""

from __future__ import annotations

import numpy as np

from grdf.jit import compiled

__all__ = ["collision_loop"]

# the constants' order in ``c``
MARGIN_LAT, MARGIN_LON, TOLERANCE, MAX_DECEL, STANDSTILL, OBSTACLE_GAP, OBSTACLE_TIME_GAP = range(7)


@compiled
def _near_now(ext: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], in_lane: np.ndarray,
              c_off: np.ndarray, p_off: np.ndarray, v_off: np.ndarray,
              pairs: tuple[np.ndarray, ...], behind: np.ndarray, first: np.ndarray,
              near0: np.ndarray, c: np.ndarray) -> None:
    """Per vehicle, its least gap at sample 0 over the check's candidates (inf: none or
    laterally clear), into ``near0``."""
    ex_lo, ex_hi, ey_lo, ey_hi = ext
    pk, pn, x_lo, x_hi, y_lo, y_hi = pairs
    for j in range(c_off.size - 1):
        for p in range(p_off[j], p_off[j + 1]):
            if not first[p]:
                continue
            best = np.inf
            k = pk[p]
            for cand in range(c_off[j], c_off[j + 1]):
                front = x_lo[p] - ex_hi[cand, k]
                rear = ex_lo[cand, k] - x_hi[p]
                lat = y_lo[p] - ey_hi[cand, k]
                lat2 = ey_lo[cand, k] - y_hi[p]
                far = lat >= c[MARGIN_LAT] or lat2 >= c[MARGIN_LAT]
                if not (far or (behind[p] and in_lane[cand, k])):
                    gap = front if front >= rear else rear
                    best = gap if gap < best else best
            near0[v_off[j] + pn[p]] = best


@compiled
def collision_loop(ext: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                   s_d: np.ndarray, in_lane: np.ndarray, c_off: np.ndarray, p_off: np.ndarray,
                   v_off: np.ndarray, pairs: tuple[np.ndarray, ...],
                   flags: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                   v_last: np.ndarray, seg_start: np.ndarray, seg_k: np.ndarray,
                   s_off: np.ndarray, creep: np.ndarray, c: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(collide, risk) per candidate (C,) and the headway shortfall per candidate and
    sample with pairs (candidate-major, check by check).

    ``ext`` (x_lo, x_hi, y_lo, y_hi) and ``s_d``, ``in_lane`` (C, K) are the candidates of
    all checks stacked; check j has candidates ``c_off[j]:c_off[j+1]``, pairs
    ``p_off[j]:p_off[j+1]`` of vehicles ``v_off[j] + pn``, samples with pairs
    ``s_off[j]:s_off[j+1]`` (first pair ``seg_start`` relative to the check's, sample
    ``seg_k``) and ``creep[j]``.  ``pairs`` = (sample, vehicle, x_lo, x_hi, y_lo, y_hi) and
    ``flags`` = (behind in a lane-flagged check, at sample 0, at the last sample with a
    speed ``v_last``, exempt) are (P,) over all pairs.
    """
    n_c = s_d.shape[0]
    near0 = np.full(v_off[-1], np.inf)
    _near_now(ext, in_lane, c_off, p_off, v_off, pairs, flags[0], flags[1], near0, c)
    thr = np.empty(near0.size)
    for j in range(c_off.size - 1):
        for v in range(v_off[j], v_off[j + 1]):
            close = near0[v] >= 0.0 and near0[v] < c[MARGIN_LON]
            thr[v] = (near0[v] - creep[j]) - c[TOLERANCE] if close else c[MARGIN_LON]
    collide = np.zeros(n_c, dtype=np.bool_)
    risk = np.empty(n_c)
    n_short = 0
    for j in range(c_off.size - 1):
        n_short += (c_off[j + 1] - c_off[j]) * (s_off[j + 1] - s_off[j])
    short = np.empty(n_short)
    out = 0
    for j in range(c_off.size - 1):
        for cand in range(c_off[j], c_off[j + 1]):
            collide[cand], risk[cand], out = _candidate(
                cand, j, ext, s_d, in_lane, p_off, v_off, pairs, flags, v_last, seg_start,
                seg_k, s_off, creep[j], near0, thr, c, short, out)  # fmt: skip
    return collide, risk, short


@compiled
def _candidate(cand: int, j: int, ext: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
               s_d: np.ndarray, in_lane: np.ndarray, p_off: np.ndarray, v_off: np.ndarray,
               pairs: tuple[np.ndarray, ...],
               flags: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
               v_last: np.ndarray, seg_start: np.ndarray, seg_k: np.ndarray,
               s_off: np.ndarray, creep: float, near0: np.ndarray, thr: np.ndarray,
               c: np.ndarray, short: np.ndarray, out: int) -> tuple[bool, float, int]:
    """One candidate of check ``j`` against the check's pairs: (collides, risk term, the
    next free entry of ``short``), its headway shortfalls written from ``short[out]``."""
    ex_lo, ex_hi, ey_lo, ey_hi = ext
    pk, pn, x_lo, x_hi, y_lo, y_hi = pairs
    behind, _, last, exempt = flags
    n_k = s_d.shape[1]
    collide = False
    least = np.inf
    seg = s_off[j]
    g_other = np.inf  # the sample's least gap to a vehicle that is not exempt
    g_ex = np.inf  # and to one that is
    ve = s_d[cand, n_k - 1] if s_d[cand, n_k - 1] >= 0.0 else 0.0
    for p in range(p_off[j], p_off[j + 1]):
        k = pk[p]
        front = x_lo[p] - ex_hi[cand, k]
        rear = ex_lo[cand, k] - x_hi[p]
        ahead = front > rear  # the other's centre is ahead of the ego's
        gap = front if front >= rear else rear
        lat = y_lo[p] - ey_hi[cand, k]
        lat2 = ey_lo[cand, k] - y_hi[p]
        if lat >= c[MARGIN_LAT] or lat2 >= c[MARGIN_LAT] or (behind[p] and in_lane[cand, k]):
            gap = np.inf  # laterally clear
        if gap < thr[v_off[j] + pn[p]]:
            collide = True
        if not ahead:  # vehicles ahead in the ego's corridor only from here
            gap = np.inf
        least = gap if gap < least else least
        if last[p]:  # terminal safety: able to brake behind it to a stop
            brake = ve * ve - v_last[p] * v_last[p]
            brake = (brake if brake >= 0.0 else 0.0) / (2.0 * c[MAX_DECEL])
            now = near0[v_off[j] + pn[p]]
            static = now - creep if now >= 0.0 and now < c[STANDSTILL] else c[STANDSTILL]
            if gap < (static + brake) - c[TOLERANCE]:
                collide = True
        if exempt[p]:
            g_ex = gap if gap < g_ex else g_ex
        else:
            g_other = gap if gap < g_other else g_other
        end = p_off[j + 1] if seg + 1 == s_off[j + 1] else p_off[j] + seg_start[seg + 1]
        if p + 1 == end:  # the sample's last pair: its headway shortfall
            g = np.inf if g_ex < g_other else g_other  # the reference: no cost
            v_k = s_d[cand, seg_k[seg]]
            want = c[OBSTACLE_GAP] + c[OBSTACLE_TIME_GAP] * (v_k if v_k >= 0.0 else 0.0)
            d = want - g
            short[out] = d if d >= 0.0 else 0.0
            out += 1
            seg += 1
            g_other = g_ex = np.inf
    low = least if least >= 0.0 else 0.0
    return collide, 1.0 / (low + 1.0), out
