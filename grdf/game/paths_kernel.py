"""The game's path predictions (:mod:`grdf.game.prediction`) as compiled loops.

:func:`lateral_loop` is ``lateral_paths_numpy``: every CAV's lateral quintic for each of
its three actions, from its communicated (y, vy, ay) to the action's lane centre, in the
time that lane change takes, held after it; :func:`others_loop` is
``predict_others_numpy``: constant speed for the sensed vehicles, braking ones braking to a
stop, lateral motion ending at the indicated lane's centre.  Every value is the same IEEE
operation on the same operands in the same order: ``T ** 2`` is ``T * T`` (NumPy's
square), ``T ** 3`` .. ``T ** 5`` are the C library's ``pow`` in both (the NumPy steps'
:func:`grdf.libm.array_power`), ``np.maximum`` / ``np.minimum`` return their second operand on ties, and
nothing is summed, so the paths are the same doubles (``tests/game/test_paths_kernel.py``;
``benchmarks/game_digest.py`` and ``loop_digest.py`` on whole episodes).
"""

from __future__ import annotations

import numpy as np

from grdf.jit import compiled
from grdf.jit_rules import maximum as _maximum
from grdf.jit_rules import minimum as _minimum

__all__ = ["lateral_loop", "others_loop"]




@compiled
def _coefficients(d0: float, v0: float, a0: float, d1: float,
                  T: float) -> tuple[float, float, float]:  # fmt: skip
    """c3, c4, c5 of the quintic from (d0, v0, a0) to (d1, 0, 0) in T (``_quintic``)."""
    T2, T3, T4, T5 = T * T, T ** 3.0, T ** 4.0, T ** 5.0
    h = d1 - d0 - v0 * T - 0.5 * a0 * T2
    dv = -v0 - a0 * T
    da = -a0
    c3 = 10.0 * h / T3 - 4.0 * dv / T2 + 0.5 * da / T
    c4 = -15.0 * h / T4 + 7.0 * dv / T3 - da / T2
    c5 = 6.0 * h / T5 - 3.0 * dv / T4 + 0.5 * da / T3
    return c3, c4, c5


@compiled
def lateral_loop(states: np.ndarray, target: np.ndarray, fields: tuple[int, int, int],
                 t: np.ndarray, c: tuple[float, float, float]
                 ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(n, 3, K+1) lateral positions and speeds of each CAV for each action: ``states``
    (n, 7) the members' states (``fields`` the columns of y, vy, ay), ``target`` (n, 3)
    each action's lane, ``t`` the times, ``c`` the lane width, the full lane change time
    and the shortest one."""
    lane_width, change_time, min_time = c
    n = states.shape[0]
    pos = np.empty((n, 3, t.size))
    vel = np.empty((n, 3, t.size))
    for i in range(n):
        d0, v0, a0 = states[i, fields[0]], states[i, fields[1]], states[i, fields[2]]
        for k in range(3):
            d1 = target[i, k] * lane_width
            frac = abs(d1 - d0) / lane_width
            T = _minimum(_maximum(change_time * frac, min_time), change_time)
            c3, c4, c5 = _coefficients(d0, v0, a0, d1, T)
            for s in range(t.size):
                tau = _minimum(t[s], T)
                pos[i, k, s] = d0 + tau * (v0 + tau * (0.5 * a0 + tau * (c3 + tau * (
                    c4 + tau * c5))))
                v = v0 + tau * (a0 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)))
                vel[i, k, s] = v if t[s] < T else 0.0
    return pos, vel


@compiled
def others_loop(motion: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                target_lane: np.ndarray, lane_width: float,
                t: np.ndarray) -> np.ndarray:  # fmt: skip
    """(4, K+1, M) predicted x, y, vx, vy of the sensed vehicles (``motion``: x, vx, ax,
    y, vy; ``target_lane`` the lanes they indicate)."""
    x0, vx, ax, y0, vy0 = motion
    out = np.empty((4, t.size, x0.size))
    for m in range(x0.size):
        b, v0 = _minimum(ax[m], 0.0), _maximum(vx[m], 0.0)
        t_stop = v0 / -b if b < 0.0 else np.inf
        centre = target_lane[m] * lane_width
        lo, hi = _minimum(y0[m], centre), _maximum(y0[m], centre)
        for s in range(t.size):
            tau = _minimum(t[s], t_stop)
            out[0, s, m] = v0 * tau + x0[m] + 0.5 * b * (tau * tau)
            out[2, s, m] = b * tau + v0
            y = _minimum(_maximum(y0[m] + vy0[m] * t[s], lo), hi)
            out[1, s, m] = y
            moving = y != y0[m] and abs(y - centre) > 1e-9
            out[3, s, m] = vy0[m] if moving else 0.0
    return out

