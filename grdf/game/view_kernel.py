"""The members' Eq. 2 messages (``grdf.game.view.eq2_states``) as one compiled loop.

:func:`eq2_loop` builds each member's (target lane, x, y, vx, vy, ax, ay) from the
snapshot as ``eq2_states_numpy`` does: the kinematic bicycle's yaw rate v tan(delta) / L,
the velocity along the heading and the acceleration with its centripetal part.  The same
IEEE operations on the same operands in the same order (``sin``, ``cos``, ``tan`` are the C
library's in both; the NumPy steps' ``tan`` is :mod:`grdf.libm`'s), so the messages are the same doubles
(``tests/game/test_view_kernel.py``; ``benchmarks/game_digest.py`` on whole episodes).
"""

from __future__ import annotations

import math

import numpy as np

from grdf.jit import compiled

__all__ = ["eq2_loop"]


@compiled
def eq2_loop(idx: np.ndarray, lanes: np.ndarray,
             motion: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                           np.ndarray], wheelbase: float) -> np.ndarray:  # fmt: skip
    """(n, 7) messages of the vehicles ``idx``: ``lanes`` the slots' target lanes,
    ``motion`` their x, y, heading, speed, accel and steering."""
    x, y, heading, speed, accel, steering = motion
    out = np.empty((idx.size, 7))
    for r in range(idx.size):
        i = idx[r]
        h, v, a = heading[i], speed[i], accel[i]
        yaw_rate = v * math.tan(steering[i]) / wheelbase
        c, s = math.cos(h), math.sin(h)
        vc, vs = v * c, v * s
        out[r, 0] = lanes[i]
        out[r, 1], out[r, 2], out[r, 3], out[r, 4] = x[i], y[i], vc, vs
        out[r, 5] = a * c - vs * yaw_rate
        out[r, 6] = a * s + vc * yaw_rate
    return out
