"""Kinematic bicycle model about the rear axle (paper Eq. 4, standard form).

    x' = v cos(psi),  y' = v sin(psi),  psi' = v tan(delta) / L,  v' = a

(the paper's Eq. 4 swaps x and y; road frame here: x along the road, y across,
psi positive towards +y).  :func:`step_bicycle` advances it by one step with
the midpoint rule in speed and heading (second order, exact for straight
motion at constant acceleration); speed is clipped at 0 (no reversing), and
when a vehicle comes to a stop inside the step it travels only up to the stop.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grdf import libm
from grdf.errors import check_range


class BicycleState(NamedTuple):
    """Rear-axle pose and speed of vehicles, arrays (n,)."""

    x: np.ndarray  # [m]
    y: np.ndarray  # [m]
    psi: np.ndarray  # [rad]
    v: np.ndarray  # [m/s]


def step_bicycle(
    x: np.ndarray,
    y: np.ndarray,
    psi: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    delta: np.ndarray,
    dt: float,
    wheelbase: float = 3.0,
) -> BicycleState:
    """Advance the kinematic bicycle by dt with acceleration a and front-wheel angle delta."""
    check_range("dt", dt, 0.0, None, low_open=True)
    check_range("wheelbase", wheelbase, 0.0, None, low_open=True)
    v0 = np.maximum(np.asarray(v, dtype=float), 0.0)
    acc = np.asarray(a, dtype=float)
    v1 = np.maximum(v0 + acc * dt, 0.0)
    # time spent moving within the step (a braking vehicle may stop inside it)
    t_move = np.where((acc < 0.0) & (v0 + acc * dt < 0.0), v0 / np.maximum(-acc, 1e-12), dt)
    dist = v0 * t_move + 0.5 * acc * t_move * t_move
    dist = np.maximum(dist, 0.0)
    curv = libm.tan(np.asarray(delta, dtype=float)) / wheelbase  # [1/m] path curvature
    dpsi = curv * dist
    psi_mid = np.asarray(psi, dtype=float) + 0.5 * dpsi
    x1 = np.asarray(x, dtype=float) + dist * np.cos(psi_mid)
    y1 = np.asarray(y, dtype=float) + dist * np.sin(psi_mid)
    psi1 = np.asarray(psi, dtype=float) + dpsi
    psi1 = (psi1 + np.pi) % (2.0 * np.pi) - np.pi
    return BicycleState(x1, y1, psi1, v1)


def lateral_accel(v: np.ndarray, delta: np.ndarray, wheelbase: float = 3.0) -> np.ndarray:
    """Centripetal acceleration v^2 tan(delta) / L of the kinematic bicycle [m/s^2]."""
    v_ = np.asarray(v, dtype=float)
    return v_ * v_ * libm.tan(np.asarray(delta, dtype=float)) / wheelbase
