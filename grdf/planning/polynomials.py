"""Quintic and quartic boundary-value polynomials for the lattice planner.

Werling et al. (2010), "Optimal trajectory generation for dynamic street
scenarios in a Frenet frame", generate every candidate from one polynomial per
axis of the road frame:

* quintic ``p(t) = c0 + c1 t + ... + c5 t^5`` meeting start (p, p', p'') at
  t = 0 and end (p, p', p'') at t = T (lateral moves, following, stopping);
* quartic ``p(t) = c0 + ... + c4 t^4`` meeting start (p, p', p'') and only the
  end (p', p'') at t = T (velocity keeping: the end position is free).

Both are solved in closed form, vectorised over any number of candidates C.
Coefficients are stored lowest order first in arrays of shape (C, 6); a
quartic has ``c5 = 0``.  :func:`evaluate` returns value and the first three
derivatives on a time grid of K points as arrays (C, K).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grdf import libm
from grdf.errors import ConfigError

ArrayLike = np.ndarray | float

N_COEFFS = 6  # [-] coefficients per polynomial (quintic; quartic pads c5 = 0)


class PolyEval(NamedTuple):
    """Value and derivatives of C polynomials on K time samples, each (C, K)."""

    p: np.ndarray  # value
    v: np.ndarray  # first derivative
    a: np.ndarray  # second derivative
    j: np.ndarray  # third derivative (jerk)


def _broadcast(*args: ArrayLike) -> list[np.ndarray]:
    """Float arrays of the inputs, broadcast to one common 1-D shape (C,)."""
    arrs = [np.asarray(a, dtype=float) for a in args]
    shape = np.broadcast_shapes(*(a.shape for a in arrs), (1,))
    if len(shape) != 1:
        raise ConfigError("shape", shape, "scalars or 1-D arrays of one length")
    return [a if a.shape == shape else np.broadcast_to(a, shape) for a in arrs]


def _check_horizon(T: np.ndarray) -> None:
    """Raise :class:`ConfigError` unless every horizon is finite and > 0."""
    if not ((T > 0.0) & (T < np.inf)).all():  # NaN fails both comparisons
        raise ConfigError("T", T.tolist(), "every horizon must be finite and > 0")


def quintic_coeffs(
    s0: ArrayLike,
    v0: ArrayLike,
    a0: ArrayLike,
    s1: ArrayLike,
    v1: ArrayLike,
    a1: ArrayLike,
    T: ArrayLike,
) -> np.ndarray:
    """Coefficients (C, 6) of quintics from (s0, v0, a0) at 0 to (s1, v1, a1) at T."""
    s0_, v0_, a0_, s1_, v1_, a1_, T_ = _broadcast(s0, v0, a0, s1, v1, a1, T)
    _check_horizon(T_)
    T2 = T_ * T_
    T3 = T2 * T_
    # Closed-form solution of the 3x3 system for c3..c5 (Werling 2010, Eq. for d(t)):
    #   c3 = [20 h - (8 v1 + 12 v0) T - (3 a0 - a1) T^2] / (2 T^3)
    #   c4 = [-30 h + (14 v1 + 16 v0) T + (3 a0 - 2 a1) T^2] / (2 T^4)
    #   c5 = [12 h - 6 (v1 + v0) T + (a1 - a0) T^2] / (2 T^5),   h = s1 - s0
    h = s1_ - s0_
    c = np.empty((T_.size, N_COEFFS))
    c[:, 0] = s0_
    c[:, 1] = v0_
    c[:, 2] = 0.5 * a0_
    c[:, 3] = (20.0 * h - (8.0 * v1_ + 12.0 * v0_) * T_ - (3.0 * a0_ - a1_) * T2) / (2.0 * T3)
    c[:, 4] = (-30.0 * h + (14.0 * v1_ + 16.0 * v0_) * T_ + (3.0 * a0_ - 2.0 * a1_) * T2) / (
        2.0 * T3 * T_
    )
    c[:, 5] = (12.0 * h - 6.0 * (v1_ + v0_) * T_ + (a1_ - a0_) * T2) / (2.0 * T3 * T2)
    return c


def quartic_coeffs(
    s0: ArrayLike,
    v0: ArrayLike,
    a0: ArrayLike,
    v1: ArrayLike,
    a1: ArrayLike,
    T: ArrayLike,
) -> np.ndarray:
    """Coefficients (C, 6) (c5 = 0) of quartics from (s0, v0, a0) to (v1, a1) at T."""
    s0_, v0_, a0_, v1_, a1_, T_ = _broadcast(s0, v0, a0, v1, a1, T)
    _check_horizon(T_)
    # From p'(T) = v1 and p''(T) = a1 with dv = v1 - v0 - a0 T and da = a1 - a0:
    #   3 c3 T^2 + 4 c4 T^3 = dv,   6 c3 T + 12 c4 T^2 = da
    #   => c3 = (3 dv - da T) / (3 T^2),   c4 = (da T - 2 dv) / (4 T^3)
    dv = v1_ - v0_ - a0_ * T_
    da = a1_ - a0_
    c = np.zeros((T_.size, N_COEFFS))
    c[:, 0] = s0_
    c[:, 1] = v0_
    c[:, 2] = 0.5 * a0_
    c[:, 3] = (3.0 * dv - da * T_) / (3.0 * T_ * T_)
    c[:, 4] = (da * T_ - 2.0 * dv) / (4.0 * libm.array_power(T_, 3))
    return c


def _horner(c: np.ndarray, t: np.ndarray) -> PolyEval:
    """Value and derivatives of coefficients c (C, 6) at times t (C, K)."""
    c0, c1, c2, c3, c4, c5 = (c[:, i : i + 1] for i in range(N_COEFFS))
    p = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * c5))))
    v = c1 + t * (2.0 * c2 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5)))
    a = 2.0 * c2 + t * (6.0 * c3 + t * (12.0 * c4 + t * 20.0 * c5))
    j = 6.0 * c3 + t * (24.0 * c4 + t * 60.0 * c5)
    return PolyEval(p, v, a, j)


def evaluate(
    coeffs: np.ndarray,
    t: np.ndarray,
    horizon: ArrayLike | None = None,
    stop_at_zero: bool = False,
) -> PolyEval:
    """Evaluate C polynomials on the time grid t (K,), optionally extended past T.

    With ``horizon`` (one T per polynomial), each polynomial holds on [0, T] and
    is continued beyond T at its end acceleration (zero jerk; acceleration and
    velocity stay continuous), so candidates with different horizons share one
    grid (Werling 2010 compares them over a common time span the same way).
    With ``stop_at_zero`` a decelerating continuation stops when its first
    derivative reaches 0 and then stays put (vehicles do not reverse).
    """
    c = np.atleast_2d(np.asarray(coeffs, dtype=float))
    tt = np.asarray(t, dtype=float).reshape(1, -1)
    if horizon is None:
        ev = _horner(c, tt)
        return PolyEval(*(np.broadcast_to(x, (c.shape[0], tt.shape[1])) for x in ev))
    T = np.asarray(horizon, dtype=float).reshape(-1, 1)
    te = np.minimum(tt, T)
    ev = _horner(c, te)
    past = tt > T
    dt = tt - te  # time since T (0 on [0, T])
    aT = np.where(past, ev.a, 0.0)
    if stop_at_zero:
        # end acceleration held until the speed reaches 0 (if it is braking), then a = 0
        t_stop = np.where(aT < 0.0, np.maximum(ev.v, 0.0) / np.maximum(-aT, 1e-12), np.inf)
        moving = dt < t_stop
        dt = np.minimum(dt, t_stop)
        a = np.where(past & ~moving, 0.0, ev.a)
    else:
        a = ev.a
    p = ev.p + ev.v * dt + 0.5 * aT * dt * dt
    v = ev.v + aT * dt
    j = np.where(past, 0.0, ev.j)
    return PolyEval(p, v, a, j)


def jerk_integral(coeffs: np.ndarray, horizon: ArrayLike) -> np.ndarray:
    """Exact integral of the squared jerk over [0, T] for each polynomial, shape (C,)."""
    c = np.atleast_2d(np.asarray(coeffs, dtype=float))
    T = _broadcast(horizon)[0] * np.ones(c.shape[0])
    # jerk(t) = 6 c3 + 24 c4 t + 60 c5 t^2 = A + B t + D t^2, squared and integrated:
    A, B, D = 6.0 * c[:, 3], 24.0 * c[:, 4], 60.0 * c[:, 5]
    return (
        A * A * T
        + A * B * T**2
        + (B * B + 2.0 * A * D) * libm.array_power(T, 3) / 3.0
        + B * D * libm.array_power(T, 4) / 2.0
        + D * D * libm.array_power(T, 5) / 5.0
    )
