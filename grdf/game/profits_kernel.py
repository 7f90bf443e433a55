"""The per-step safety profit of :func:`grdf.game.profits.safety` as one compiled loop.

:func:`safety_steps` gives, per step, row and CAV, what ``safety_numpy`` sums over the
steps: minus w_ris times the normalised risk field at the CAV's body centre (Eq. 12, the
strongest kernel over the other vehicles and the other members), plus the capped TTC part
and the clipped distance part (Eq. 23).  Every value is the same IEEE operation on the same
operands in the same order, the field's ``exp``, ``hypot`` and ``d ** k1`` are the
C library's in both (:mod:`grdf.libm`; NumPy's ``hypot`` is the C library's), ``d ** 2`` is
``d * d`` as NumPy's power makes it, and the one reduction is a maximum; the mean over the steps stays NumPy's
(``np.add.reduce`` does not always add the steps in order), so the profits are the same
doubles (``tests/game/test_profits_kernel.py``, ``benchmarks/game_digest.py``).
"""

from __future__ import annotations

import math

import numpy as np

from grdf.jit import compiled

__all__ = ["safety_steps"]

# the constants' order in ``c``
(X_OFF, W_RIS, K_TAU, K_D, TTC_CAP, MEMBER_GAP, GAP_JAM, GAP_TIME, GRM, D_MIN, K1, K2, V_CAP,
 INV_NORM, SELF) = range(15)


@compiled
def _field(rx: float, ry: float, dvx: float, dvy: float, c: np.ndarray) -> float:
    """Eq. 12's kernel of an object at (-rx, -ry) from the point, moving at (dvx, dvy)
    relative to it: grm / max(d, d_min)^k1 exp(k2 clip(closing speed))."""
    dist = math.hypot(rx, ry)
    dot = (dvx * rx + ry * dvy) / (dist if dist >= 1e-9 else 1e-9)
    d = dist if dist >= c[D_MIN] else c[D_MIN]
    v = dot if dot >= -c[V_CAP] else -c[V_CAP]
    v = v if v <= c[V_CAP] else c[V_CAP]
    power = d * d if c[K1] == 2.0 else (d if c[K1] == 1.0 else d ** c[K1])
    return c[GRM] / power * math.exp(c[K2] * v)


@compiled
def safety_steps(x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray,
                 gap: np.ndarray, closing: np.ndarray, front: np.ndarray,
                 ox: np.ndarray, oy: np.ndarray, ovx: np.ndarray, ovy: np.ndarray,
                 c: np.ndarray) -> np.ndarray:
    """(K, A, n) the safety profit of every step after the first.

    ``x``, ``y``, ``vx``, ``vy``, ``gap``, ``closing``, ``front`` (K, A, n) the prediction's
    steps 1..K; ``ox`` (K, M) the other vehicles' body centres, ``oy``, ``ovx``, ``ovy`` their
    predictions; ``c`` the constants in the order above (X_OFF: rear axle to body centre).
    """
    k_n, a_rows, n = x.shape
    out = np.empty((k_n, a_rows, n))
    for k in range(k_n):
        for a in range(a_rows):
            for i in range(n):
                xc, yi = x[k, a, i] + c[X_OFF], y[k, a, i]
                e = 0.0
                for m in range(ox.shape[1]):
                    f = _field(xc - ox[k, m], yi - oy[k, m], ovx[k, m] - vx[k, a, i],
                               ovy[k, m] - vy[k, a, i], c)
                    e = f if f > e else e
                for j in range(n):  # the members, a CAV's own column moved far away
                    rx = (xc - (x[k, a, j] + c[X_OFF])) + (c[SELF] if j == i else 0.0)
                    f = _field(rx, yi - y[k, a, j], vx[k, a, j] - vx[k, a, i],
                               vy[k, a, j] - vy[k, a, i], c)
                    e = f if f > e else e
                e = e * c[INV_NORM]
                total = (e if e <= 1.0 else 1.0) * -c[W_RIS]
                g, cl = gap[k, a, i], closing[k, a, i]
                ttc = (g if g >= 0.0 else 0.0) / cl if cl > 1e-9 else np.inf
                ttc_part = (ttc if ttc <= c[TTC_CAP] else c[TTC_CAP]) / c[TTC_CAP]
                total = total + (ttc_part if c[K_TAU] == 1.0 else c[K_TAU] * ttc_part)
                d_safe = c[MEMBER_GAP] if front[k, a, i] else c[GAP_JAM] + c[GAP_TIME] * vx[k, a, i]
                d_part = g / (d_safe if d_safe >= 1e-6 else 1e-6)
                d_part = d_part if d_part >= 0.0 else 0.0
                d_part = d_part if d_part <= 1.0 else 1.0
                out[k, a, i] = total + (d_part if c[K_D] == 1.0 else c[K_D] * d_part)
    return out
