"""LQR longitudinal control of the execution layer (paper Section III.B).

Two discrete-time regulators at the simulation step dt, both solved with
``scipy.linalg.solve_discrete_are``:

*Following (CACC).*  State e = [spacing error, relative speed] with
spacing error = x_pred - x_ego - d_target (rear axles) and relative speed =
v_pred - v_ego.  The ego acceleration u is the input and the predecessor's
communicated acceleration w a measured disturbance.  With zero-order hold,

    e[k+1] = A e[k] + B (u[k] - w[k]),   A = [[1, dt], [0, 1]],
                                         B = -[[dt^2 / 2], [dt]],

so the law u = w - K e (feed-forward of w, LQR feedback on e) cancels the
disturbance and leaves e[k+1] = (A - B K) e[k].

*Speed tracking.*  State z = [v_ref - v, integral of (v_ref - v)], input
u - a_ref (a_ref = planned acceleration, fed forward):

    z[k+1] = [[1, 0], [dt, 1]] z[k] + [[-dt], [-dt^2 / 2]] (u[k] - a_ref[k]).

Weights: the cost is written in continuous time, sum (e' Q e + u' R u) dt, so
the discrete weights are Q dt and R dt and the gains barely depend on dt.
Defaults: following Q = diag(1 [1/m^2], 2 [s^2/m^2]), R = 1 [s^4/m^2] gives a
critically damped spacing loop with natural frequency ~1 rad/s; tracking
Q = diag(2, 0.1), R = 1.  Actuator limits: acceleration in
[-max_decel, max_accel] and |jerk| <= max_jerk over each step.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from grdf.errors import ConfigError, check_finite, check_range, number_array, shown


@dataclass(frozen=True)
class LQRParams:
    """Weights, time step and actuator limits of the longitudinal LQR controllers."""

    dt: float = 1.0 / 15.0  # [s] simulation step
    q_gap: float = 1.0  # [1/m^2] weight on the spacing error
    q_rel_speed: float = 2.0  # [s^2/m^2] weight on the relative speed
    r_follow: float = 1.0  # [s^4/m^2] weight on the acceleration (following)
    q_speed: float = 2.0  # [s^2/m^2] weight on the speed error (tracking)
    q_speed_int: float = 0.1  # [1/m^2] weight on its integral (tracking)
    r_track: float = 1.0  # [s^4/m^2] weight on the acceleration (tracking)
    max_accel: float = 3.0  # [m/s^2]
    max_decel: float = 6.0  # [m/s^2] positive number
    max_jerk: float = 10.0  # [m/s^3]
    int_limit: float = 5.0  # [m] anti-windup clamp of the speed-error integral

    def __post_init__(self) -> None:
        check_range("dt", self.dt, 0.0, 1.0, low_open=True)
        # q_speed_int > 0: the integral of the speed error is a mode at eigenvalue 1 that
        # nothing else in the tracking cost sees, so without its weight the Riccati
        # equation has no stabilising solution.
        for name in ("q_gap", "r_follow", "q_speed", "q_speed_int", "r_track", "max_accel",
                     "max_decel", "max_jerk"):  # fmt: skip
            check_range(name, getattr(self, name), 0.0, None, low_open=True)
        for name in ("q_rel_speed", "int_limit"):
            check_range(name, getattr(self, name), 0.0, None)


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Discrete LQR gain K = (R + B'PB)^-1 B'PA with P from the discrete Riccati equation.

    Q (n, n) must be symmetric positive semi-definite and R (m, m) symmetric positive
    definite; a problem without a stabilising solution ((A, B) not stabilisable, or modes
    of A on the unit circle that Q does not see) is a :class:`ConfigError`, not a LinAlgError.
    """
    A, B = _real_matrix("A", A), _real_matrix("B", B)
    Q, R = _real_matrix("Q", Q), _real_matrix("R", R)
    n, m = A.shape[0], B.shape[1]
    if A.shape != (n, n) or B.shape[0] != n:
        raise ConfigError("A/B", (A.shape, B.shape), "A square (n, n) and B (n, m)")
    _check_weight("Q", Q, n, definite=False)
    _check_weight("R", R, m, definite=True)
    try:
        P = solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ConfigError("A/B/Q/R", "no stabilising Riccati solution",
                          f"(A, B) stabilisable and (A, Q) detectable ({exc})") from None
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def _real_matrix(name: str, value: np.ndarray) -> np.ndarray:
    """``value`` as a finite 2-D float array, or ConfigError naming ``name``."""
    arr = np.atleast_2d(number_array(name, value, "a matrix of numbers"))
    if arr.ndim != 2:
        raise ConfigError(name, arr.shape, "a 2-D matrix")
    check_finite((name, arr), allowed="finite entries")
    return arr


def _check_weight(name: str, W: np.ndarray, size: int, *, definite: bool) -> None:
    """ConfigError unless the weight W is (size, size), symmetric and positive
    (semi-)definite; the eigenvalue test allows rounding of 1e-12 relative to |W|."""
    kind = "definite" if definite else "semi-definite"
    if W.shape != (size, size):
        raise ConfigError(name, W.shape, f"a symmetric positive {kind} ({size}, {size}) matrix")
    scale = max(float(np.abs(W).max()), 1.0)
    if not np.allclose(W, W.T, rtol=0.0, atol=1e-12 * scale):
        raise ConfigError(name, shown(W), "a symmetric matrix")
    low = float(np.linalg.eigvalsh(W).min())
    if low < -1e-12 * scale or (definite and low <= 0.0):
        raise ConfigError(name, shown(W), f"positive {kind} (smallest eigenvalue {low:g})")


def _check_dt(dt: float) -> None:
    """ConfigError unless the model step is a finite dt > 0 [s]."""
    check_range("dt", dt, 0.0, None, low_open=True)


def follow_model(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the spacing-error / relative-speed model with input u - a_pred."""
    _check_dt(dt)
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = -np.array([[0.5 * dt * dt], [dt]])
    return A, B


def track_model(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the speed-error / integral model with input u - a_ref."""
    _check_dt(dt)
    A = np.array([[1.0, 0.0], [dt, 1.0]])
    B = -np.array([[dt], [0.5 * dt * dt]])
    return A, B


# The gains depend only on dt and the weights, so they are solved once per distinct
# (dt, q1, q2, r), keyed by the exact floats (no rounding of the key: a cached gain is the
# very array a fresh solve gives).  ExecutionController.reset asks for both every episode,
# and solve_discrete_are costs 0.6 ms to (BLAS threads on busy cores) 100 ms.
@functools.lru_cache(maxsize=64)
def _solved_gain(model: str, dt: float, q1: float, q2: float, r: float) -> np.ndarray:
    """Read-only LQR gain of the ``"follow"`` or ``"track"`` model with Q = diag(q1, q2) dt
    and R = r dt."""
    A, B = follow_model(dt) if model == "follow" else track_model(dt)
    K = lqr_gain(A, B, np.diag([q1, q2]) * dt, np.array([[r]]) * dt)[0]
    K.setflags(write=False)
    return K


def follow_gain(params: LQRParams) -> np.ndarray:
    """LQR gain (2,) on (spacing error, relative speed) for following (a fresh copy)."""
    p = params
    return _solved_gain("follow", float(p.dt), float(p.q_gap), float(p.q_rel_speed),
                        float(p.r_follow)).copy()  # fmt: skip


def track_gain(params: LQRParams) -> np.ndarray:
    """LQR gain (2,) on (speed error, integral of speed error) for speed tracking (a copy)."""
    p = params
    return _solved_gain("track", float(p.dt), float(p.q_speed), float(p.q_speed_int),
                        float(p.r_track)).copy()  # fmt: skip


def apply_actuator_limits(
    accel_cmd: np.ndarray, accel_prev: np.ndarray, params: LQRParams
) -> np.ndarray:
    """Clip commands to [-max_decel, max_accel], then to a jerk of max_jerk over dt."""
    a = np.clip(np.asarray(accel_cmd, dtype=float), -params.max_decel, params.max_accel)
    prev = np.clip(np.asarray(accel_prev, dtype=float), -params.max_decel, params.max_accel)
    step = params.max_jerk * params.dt
    return np.clip(a, prev - step, prev + step)


def follow_accel_unlimited(
    gap_error: np.ndarray,
    rel_speed: np.ndarray,
    pred_accel: np.ndarray,
    gain: np.ndarray,
) -> np.ndarray:
    """CACC law u = a_pred - K [gap_error, rel_speed] before actuator limits."""
    return (
        np.asarray(pred_accel) - gain[0] * np.asarray(gap_error) - gain[1] * np.asarray(rel_speed)
    )


def follow_accel(
    gap_error: np.ndarray,
    rel_speed: np.ndarray,
    pred_accel: np.ndarray,
    ego_accel_prev: np.ndarray,
    params: LQRParams,
    gain: np.ndarray | None = None,
) -> np.ndarray:
    """Following acceleration (vectorised over vehicles) within the actuator limits."""
    k = follow_gain(params) if gain is None else gain
    u = follow_accel_unlimited(gap_error, rel_speed, pred_accel, k)
    return apply_actuator_limits(u, ego_accel_prev, params)


def track_speed_unlimited(
    speed_error: np.ndarray,
    speed_error_int: np.ndarray,
    accel_ref: np.ndarray,
    gain: np.ndarray,
) -> np.ndarray:
    """Speed-tracking law u = a_ref - K [v_ref - v, integral] before actuator limits."""
    return (
        np.asarray(accel_ref)
        - gain[0] * np.asarray(speed_error)
        - gain[1] * np.asarray(speed_error_int)
    )


def update_speed_integral(
    speed_error_int: np.ndarray,
    speed_error: np.ndarray,
    saturated: np.ndarray,
    params: LQRParams,
) -> np.ndarray:
    """Integrate the speed error (not while saturated: anti-windup), clamped."""
    inc = np.where(saturated, 0.0, np.asarray(speed_error) * params.dt)
    return np.clip(np.asarray(speed_error_int) + inc, -params.int_limit, params.int_limit)
