"""Boundary conditions and derivatives of the quintic/quartic solvers."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.errors import ConfigError
from grdf.planning.polynomials import (
    evaluate,
    jerk_integral,
    quartic_coeffs,
    quintic_coeffs,
)

C = 200


def _random_bc(seed: int) -> tuple[np.ndarray, ...]:
    """C random boundary conditions of one seed (each test its own: a shared generator
    gave each test draws that depended on which tests its pytest-xdist worker ran first)."""
    rng = np.random.default_rng(seed)
    s0, v0, a0 = rng.normal(0, 10, C), rng.normal(20, 5, C), rng.normal(0, 2, C)
    s1, v1, a1 = rng.normal(100, 30, C), rng.normal(20, 5, C), rng.normal(0, 2, C)
    T = rng.uniform(0.5, 10.0, C)
    return s0, v0, a0, s1, v1, a1, T


def test_quintic_boundary_conditions() -> None:
    s0, v0, a0, s1, v1, a1, T = _random_bc(7)
    c = quintic_coeffs(s0, v0, a0, s1, v1, a1, T)
    assert c.shape == (C, 6)
    start = evaluate(c, np.zeros(1))
    np.testing.assert_allclose(start.p[:, 0], s0, atol=1e-12)
    np.testing.assert_allclose(start.v[:, 0], v0, atol=1e-12)
    np.testing.assert_allclose(start.a[:, 0], a0, atol=1e-12)
    for i in range(0, C, 17):
        e = evaluate(c[i : i + 1], np.array([T[i]]))
        np.testing.assert_allclose([e.p[0, 0], e.v[0, 0], e.a[0, 0]], [s1[i], v1[i], a1[i]],
                                   atol=1e-9, rtol=1e-9)  # fmt: skip


def test_quintic_end_state_vectorised() -> None:
    """All candidates at once: the end state at t = T via a per-row horizon grid."""
    s0, v0, a0, s1, v1, a1, T = _random_bc(8)
    c = quintic_coeffs(s0, v0, a0, s1, v1, a1, T)
    # evaluate at t = T for every row using the horizon clamp (t_grid beyond every T)
    ev = evaluate(c, np.array([0.0, 100.0]), T)
    # past T the polynomial continues at its end acceleration (zero jerk)
    dt = 100.0 - T
    np.testing.assert_allclose(ev.p[:, 1] - v1 * dt - 0.5 * a1 * dt * dt, s1, atol=1e-7,
                               rtol=1e-12)  # fmt: skip
    np.testing.assert_allclose(ev.v[:, 1], v1 + a1 * dt, atol=1e-8)
    np.testing.assert_allclose(ev.a[:, 1], a1, atol=1e-9)
    assert np.all(ev.j[:, 1] == 0.0)


def test_extension_stops_at_zero_speed() -> None:
    c = quintic_coeffs(0.0, 10.0, 0.0, 20.0, 2.0, -2.0, 2.0)
    ev = evaluate(c, np.array([2.0, 3.0, 10.0]), 2.0, stop_at_zero=True)
    # from v=2, a=-2 at T=2 it stops 1 s later, 1 m further on, and stays
    np.testing.assert_allclose(ev.p[0], [20.0, 21.0, 21.0], atol=1e-9)
    np.testing.assert_allclose(ev.v[0], [2.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(ev.a[0], [-2.0, 0.0, 0.0], atol=1e-9)


def test_quartic_boundary_conditions() -> None:
    s0, v0, a0, _, v1, a1, T = _random_bc(9)
    c = quartic_coeffs(s0, v0, a0, v1, a1, T)
    assert np.all(c[:, 5] == 0.0)
    for i in range(0, C, 13):
        e = evaluate(c[i : i + 1], np.array([0.0, T[i]]))
        np.testing.assert_allclose([e.p[0, 0], e.v[0, 0], e.a[0, 0]], [s0[i], v0[i], a0[i]],
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose([e.v[0, 1], e.a[0, 1]], [v1[i], a1[i]], atol=1e-9)


def test_derivatives_match_finite_differences() -> None:
    c = quintic_coeffs(0.0, 20.0, 1.0, 90.0, 25.0, -0.5, 4.0)
    t = np.linspace(0.0, 4.0, 4001)
    ev = evaluate(c, t)
    h = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(ev.p[0], h)[1:-1], ev.v[0, 1:-1], atol=1e-5)
    np.testing.assert_allclose(np.gradient(ev.v[0], h)[1:-1], ev.a[0, 1:-1], atol=1e-5)
    np.testing.assert_allclose(np.gradient(ev.a[0], h)[1:-1], ev.j[0, 1:-1], atol=1e-5)


def test_jerk_integral_matches_quadrature() -> None:
    s0, v0, a0, s1, v1, a1, T = _random_bc(10)
    c = quintic_coeffs(s0[:5], v0[:5], a0[:5], s1[:5], v1[:5], a1[:5], T[:5])
    exact = jerk_integral(c, T[:5])
    for i in range(5):
        t = np.linspace(0.0, T[i], 20001)
        j = evaluate(c[i : i + 1], t).j[0]
        np.testing.assert_allclose(exact[i], np.trapezoid(j * j, t), rtol=1e-6)


def test_known_lane_change_peak_acceleration() -> None:
    """A 4 m quintic lane change in T has peak |d''| = 10 D / (sqrt(3) T^2)."""
    T = 4.0
    c = quintic_coeffs(0.0, 0.0, 0.0, 4.0, 0.0, 0.0, T)
    ev = evaluate(c, np.linspace(0.0, T, 40001))
    assert np.abs(ev.a).max() == pytest.approx(10 * 4.0 / (np.sqrt(3) * T * T), rel=1e-6)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf])
def test_bad_horizon_raises(bad: float) -> None:
    with pytest.raises(ConfigError):
        quintic_coeffs(0, 0, 0, 1, 0, 0, bad)
    with pytest.raises(ConfigError):
        quartic_coeffs(0, 0, 0, 1, 0, bad)
