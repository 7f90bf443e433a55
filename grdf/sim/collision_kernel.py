"""The collision broad phase (``grdf.sim.collision.candidate_pairs``) as one compiled loop.

:func:`sweep_loop` takes the bodies sorted by (road, x) and compares each with its k-th
successor for k = 1, 2, ... while any successor is within reach, as ``candidate_pairs_numpy``
does with one array operation per k: the same comparisons of the same sums and
differences, the pairs in the same order (by k, then by position in the sort).  The sort
stays NumPy's; the narrow phase (the separating-axis test) stays NumPy's too.
"""

from __future__ import annotations

import numpy as np

from grdf.jit import compiled

__all__ = ["sweep_loop"]


@compiled
def _near(xs: np.ndarray, gs: np.ndarray, p: int, k: int, reach: float) -> bool:
    """Whether the k-th successor of sorted body ``p`` is within reach (and on its road)."""
    return xs[p + k] - xs[p] < reach and (gs.size == 0 or gs[p + k] == gs[p])


@compiled
def sweep_loop(order: np.ndarray, sorted_boxes: tuple[np.ndarray, np.ndarray, np.ndarray,
                                                      np.ndarray],
               gs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Pairs (i, j) of bodies whose boxes overlap: ``order`` the sort, ``sorted_boxes``
    the sorted centres x, y and half extents rx, ry, ``gs`` the sorted roads (empty: one)."""
    xs, ys, rxs, rys = sorted_boxes
    n = xs.size
    reach = 2.0 * rxs.max()
    ii = np.empty(16, dtype=np.int64)
    jj = np.empty(16, dtype=np.int64)
    count = 0
    for k in range(1, n):
        if not any_near(xs, gs, k, reach):
            break
        for p in range(n - k):
            dx = xs[p + k] - xs[p]
            close = dx < rxs[p + k] + rxs[p] and abs(ys[p + k] - ys[p]) < rys[p + k] + rys[p]
            if close and (gs.size == 0 or _near(xs, gs, p, k, reach)):
                if count == ii.size:
                    ii, jj = np.concatenate((ii, ii)), np.concatenate((jj, jj))
                ii[count], jj[count] = order[p], order[p + k]
                count += 1
    return ii[:count].copy(), jj[:count].copy()


@compiled
def any_near(xs: np.ndarray, gs: np.ndarray, k: int, reach: float) -> bool:
    """Whether any body has its k-th successor within reach (the sweep goes on)."""
    for p in range(xs.size - k):
        if _near(xs, gs, p, k, reach):
            return True
    return False
