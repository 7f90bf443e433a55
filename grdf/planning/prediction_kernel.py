"""The planner's constant-acceleration prediction (``predict_constant_accel``) as one
compiled loop.

:func:`constant_accel_loop` gives, per sample and vehicle, what
``predict_constant_accel_numpy`` gives on whole (K, N) arrays: a braking vehicle stops at
t = v0 / |a| and stays put, every other one keeps its acceleration.  The same IEEE
operations on the same operands in the same order (``np.maximum`` / ``np.minimum``
returning their second operand on ties), no sum, so the same doubles
(``tests/planning/test_prediction_kernel.py``; ``benchmarks/planner_digest.py``).
"""

from __future__ import annotations

import numpy as np

from grdf.jit import compiled
from grdf.jit_rules import maximum as _maximum
from grdf.jit_rules import minimum as _minimum

__all__ = ["constant_accel_loop"]




@compiled
def constant_accel_loop(x: np.ndarray, vx: np.ndarray, ax: np.ndarray, t: np.ndarray,
                        eps: float) -> np.ndarray:
    """(3, K, N) positions, speeds and accelerations of N vehicles at the K times ``t``."""
    out = np.empty((3, t.size, x.size))
    for n in range(x.size):
        v0, a = _maximum(vx[n], 0.0), ax[n]
        t_stop = v0 / _maximum(-a, eps) if a < 0.0 else np.inf
        for k in range(t.size):
            te = _minimum(t[k], t_stop)
            out[0, k, n] = x[n] + v0 * te + 0.5 * a * te * te
            out[1, k, n] = _maximum(v0 + a * te, 0.0)
            out[2, k, n] = a if t[k] < t_stop else 0.0
    return out
