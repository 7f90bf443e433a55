"""LQR longitudinal control: gains, closed-loop stability, limits."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.control import (
    LQRParams,
    apply_actuator_limits,
    follow_accel,
    follow_gain,
    follow_model,
    lqr_gain,
    track_gain,
    track_model,
)
from grdf.errors import ConfigError


def test_follow_gain_stabilises() -> None:
    p = LQRParams()
    A, B = follow_model(p.dt)
    K = follow_gain(p)
    eig = np.linalg.eigvals(A - B @ K[None, :])
    assert np.all(np.abs(eig) < 1.0)
    # accelerate when too far behind or when the predecessor is faster
    assert K[0] < 0.0 and K[1] < 0.0
    # continuous-time equivalent: omega_n ~ 1 rad/s, damping ~ 1 (see lqr.py docstring)
    assert -K[0] == pytest.approx(0.94, abs=0.05)
    assert -K[1] == pytest.approx(1.90, abs=0.1)


def test_track_gain_stabilises() -> None:
    p = LQRParams()
    A, B = track_model(p.dt)
    K = track_gain(p)
    assert np.all(np.abs(np.linalg.eigvals(A - B @ K[None, :])) < 1.0)


def test_lqr_gain_matches_scalar_riccati() -> None:
    # x+ = x + u, cost x^2 + u^2: P = (1 + sqrt 5) / 2, K = P / (1 + P)
    K = lqr_gain(np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]))
    P = (1.0 + np.sqrt(5.0)) / 2.0
    assert K[0, 0] == pytest.approx(P / (1.0 + P), rel=1e-10)


def test_follow_accel_vectorised_and_feedforward() -> None:
    p = LQRParams(max_jerk=1e6)
    zero = np.zeros(3)
    a_pred = np.array([-1.0, 0.0, 1.0])
    # no error: pure feed-forward of the predecessor acceleration
    np.testing.assert_allclose(follow_accel(zero, zero, a_pred, a_pred, p), a_pred)
    # too far behind: accelerate; too close: brake
    a = follow_accel(np.array([2.0, 0.0, -2.0]), zero, zero, zero, p)
    assert a[0] > 0.0 and a[1] == 0.0 and a[2] < 0.0


def test_actuator_limits() -> None:
    p = LQRParams()
    step = p.max_jerk * p.dt
    a = apply_actuator_limits(np.array([10.0, -10.0, 0.2]), np.array([0.0, -5.9, 0.0]), p)
    np.testing.assert_allclose(a, [step, -p.max_decel, 0.2])


def test_closed_loop_spacing_converges_within_limits() -> None:
    """A follower starting 3 m too far behind closes the gap, jerk/accel within limits."""
    p = LQRParams()
    K = follow_gain(p)
    x = np.array([0.0, -13.0])
    v = np.array([20.0, 20.0])
    a = np.zeros(2)
    hist = []
    for _ in range(int(20 / p.dt)):
        a_new = follow_accel(x[:1] - x[1:] - 10.0, v[:1] - v[1:], a[:1], a[1:], p, K)
        jerk = (a_new - a[1:]) / p.dt
        assert np.all(np.abs(jerk) <= p.max_jerk + 1e-9)
        a = np.r_[0.0, a_new]
        x = x + v * p.dt + 0.5 * a * p.dt**2
        v = v + a * p.dt
        hist.append(x[0] - x[1] - 10.0)
    e = np.array(hist)
    assert abs(e[-1]) < 0.01
    assert np.all(a <= p.max_accel) and e.min() > -0.3  # barely overshoots


@pytest.mark.parametrize("kw", [{"dt": 0.0}, {"q_gap": 0.0}, {"r_follow": -1.0},
                                {"max_jerk": 0.0}, {"q_speed_int": 0.0}])  # fmt: skip
def test_bad_params_raise(kw: dict) -> None:
    with pytest.raises(ConfigError):
        LQRParams(**kw)


@pytest.mark.parametrize("dt", [1.0 / 15.0, 0.1])
def test_cached_gains_equal_a_fresh_solve(dt: float) -> None:
    """follow_gain / track_gain are cached: bit for bit the gain of solving the Riccati
    equation anew with the same dt and weights, different for other weights, and each
    call returns its own array."""
    for q1, q2, r in ((1.0, 2.0, 1.0), (3.0, 0.5, 2.0)):
        p = LQRParams(dt=dt, q_gap=q1, q_rel_speed=q2, r_follow=r, q_speed=q1,
                      q_speed_int=q2, r_track=r)
        A, B = follow_model(dt)
        fresh = lqr_gain(A, B, np.diag([q1, q2]) * dt, np.array([[r]]) * dt)[0]
        assert np.array_equal(follow_gain(p), fresh)
        A, B = track_model(dt)
        fresh = lqr_gain(A, B, np.diag([q1, q2]) * dt, np.array([[r]]) * dt)[0]
        assert np.array_equal(track_gain(p), fresh)
    assert not np.array_equal(follow_gain(LQRParams(dt=dt)), follow_gain(LQRParams(dt=dt,
                                                                                 q_gap=3.0)))
    k = follow_gain(LQRParams(dt=dt))
    k[0] = 123.0  # callers may scribble on their copy
    assert follow_gain(LQRParams(dt=dt))[0] != 123.0


def _riccati_by_iteration(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray
                          ) -> np.ndarray:
    """The LQR gain by iterating the finite-horizon Riccati recursion to its fixed point
    (textbook value iteration; no Schur decomposition as in scipy's DARE solver)."""
    P = Q.copy()
    for _ in range(20_000):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P_next = Q + A.T @ P @ (A - B @ K)
        if np.allclose(P_next, P, rtol=1e-14, atol=0.0):
            break
        P = 0.5 * (P_next + P_next.T)
    return K


@pytest.mark.parametrize("dt, q1, q2, r", [(1 / 15, 1.0, 2.0, 1.0), (0.1, 5.0, 0.01, 0.3),
                                           (0.02, 0.5, 3.0, 2.0)])
def test_lqr_gain_equals_the_riccati_recursion_fixed_point(dt: float, q1: float, q2: float,
                                                           r: float) -> None:
    for A, B in (follow_model(dt), track_model(dt)):
        Q, R = np.diag([q1, q2]) * dt, np.array([[r]]) * dt
        np.testing.assert_allclose(lqr_gain(A, B, Q, R), _riccati_by_iteration(A, B, Q, R),
                                   rtol=1e-7)


@pytest.mark.parametrize("A, B, Q, R, field", [
    (np.eye(2), np.ones((2, 1)), -np.eye(2), np.eye(1), "Q"),  # not semi-definite
    (np.eye(2), np.ones((2, 1)), np.array([[1.0, 1.0], [0.0, 1.0]]), np.eye(1), "Q"),  # asym.
    (np.eye(2), np.ones((2, 1)), np.eye(3), np.eye(1), "Q"),  # wrong size
    (np.eye(2), np.ones((2, 1)), np.eye(2), np.zeros((1, 1)), "R"),  # not definite
    (np.eye(2) * np.nan, np.ones((2, 1)), np.eye(2), np.eye(1), "A"),
    ("a", np.ones((2, 1)), np.eye(2), np.eye(1), "A"),
    (2 * np.eye(2), np.zeros((2, 1)), np.eye(2), np.eye(1), "A/B/Q/R"),  # unstable, no input
])
def test_lqr_gain_refuses_bad_problems_with_one_line(A: object, B: object, Q: object,
                                                     R: object, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        lqr_gain(A, B, Q, R)  # type: ignore[arg-type]
    assert info.value.field == field and "\n" not in str(info.value)


@pytest.mark.parametrize("model", [follow_model, track_model])
@pytest.mark.parametrize("dt", [0.0, -0.1, float("nan"), float("inf")])
def test_models_refuse_a_step_that_is_not_positive(model: object, dt: float) -> None:
    with pytest.raises(ConfigError, match="dt"):
        model(dt)  # type: ignore[operator]
