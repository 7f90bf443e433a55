"""The gap and same-space rules of :mod:`grdf.game.pruning` as compiled loops.

:func:`unsafe_gap_loop` and :func:`same_space_loop` decide, element by element, what
``unsafe_gaps_numpy`` and ``same_space_numpy`` decide on whole arrays: every distance and
required gap is the same IEEE operation on the same operands in the same order, and the
results are comparisons and "any" over them, so the tables are the same
(``tests/game/test_pruning_kernel.py`` on random scenes, ``benchmarks/game_digest.py`` on
whole episodes).  Compiled by :func:`grdf.jit.compiled`; imported on the first pruning.
"""

from __future__ import annotations

import numpy as np

from grdf.jit import compiled

__all__ = ["same_space_loop", "unsafe_gap_loop"]


@compiled
def unsafe_gap_loop(lat_y: np.ndarray, centre: np.ndarray, enters: np.ndarray,
                    x0: np.ndarray, v: np.ndarray, t: np.ndarray, ox: np.ndarray,
                    oy: np.ndarray, ovx: np.ndarray, o_width: np.ndarray,
                    o_length: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(n, 3) lane changes (``enters``) into a gap the predicted traffic makes unsafe.

    ``lat_y`` (n, 3, K+1) each action's lateral path, ``centre`` (n, 3) its target lane's
    centre [m], ``x0``, ``v`` (n,) positions and speeds (>= 0) now, ``t`` (K+1,) the times,
    ``ox``, ``oy``, ``ovx`` (K+1, M) and ``o_width``, ``o_length`` (M,) the other vehicles;
    ``c`` = (lane width, own width, own length, jam_gap, time_gap_front, time_gap_rear,
    closing_horizon).
    """
    w, width, length, jam, tg_front, tg_rear, horizon = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    n = lat_y.shape[0]
    k1, m_count = ox.shape
    bad = np.zeros((n, 3), dtype=np.bool_)
    ego_lim = 0.5 * (w + width)
    for i in range(n):
        vi = v[i]
        for a in range(3):
            if not enters[i, a]:
                continue
            for k in range(k1):
                if not abs(lat_y[i, a, k] - centre[i, a]) < ego_lim:
                    continue
                x_ego = x0[i] + vi * t[k]
                for m in range(m_count):
                    if not abs(oy[k, m] - centre[i, a]) < 0.5 * (w + o_width[m]):
                        continue
                    vo = ovx[k, m]
                    dx = ox[k, m] - x_ego
                    if dx >= 0.0:
                        need = (jam + tg_front * vi) + horizon * max(vi - vo, 0.0)
                        short = dx - length < need
                    else:
                        need = (jam + tg_rear * vo) + horizon * max(vo - vi, 0.0)
                        short = -dx - o_length[m] < need
                    if short:
                        bad[i, a] = True
                        break
                if bad[i, a]:
                    break
    return bad


@compiled
def same_space_loop(lat_y: np.ndarray, enters: np.ndarray, x0: np.ndarray, v: np.ndarray,
                    t: np.ndarray, lim_x: float, lim_y: float) -> np.ndarray:
    """(n, 3, n, 3): CAV i playing a and CAV j playing b aim at the same space at some step
    k >= 1 (closer than ``lim_x`` along and ``lim_y`` across the road, at least one of
    them changing lanes); ``t`` (K+1,) the times, ``x0``, ``v`` (n,) positions and speeds
    (>= 0) now."""
    n, _, k1 = lat_y.shape
    x = np.empty((n, k1))
    for i in range(n):
        for k in range(1, k1):
            x[i, k] = x0[i] + v[i] * t[k]
    out = np.zeros((n, 3, n, 3), dtype=np.bool_)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            for a in range(3):
                for b in range(3):
                    if not (enters[i, a] or enters[j, b]):
                        continue
                    for k in range(1, k1):
                        if (abs(x[i, k] - x[j, k]) < lim_x
                                and abs(lat_y[i, a, k] - lat_y[j, b, k]) < lim_y):
                            out[i, a, j, b] = True
                            break
    return out
