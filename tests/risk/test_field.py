"""Tests of the driving risk field (Eq. 12) and its heat map."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.risk import (
    RiskFieldParams,
    closing_speed,
    field_at,
    field_normaliser,
    max_risk_per_vehicle,
    platoon_risk,
    plot_risk_field,
)

P = RiskFieldParams()
EMPTY = np.zeros((0, 2))


def test_defaults_documented_values() -> None:
    assert (P.k1, P.k2, P.d_min, P.grm, P.v_max) == (2.0, 0.05, 5.0, 1.0, 40.0)
    assert P.centre_offset == pytest.approx(1.5)  # 5/2 - 1
    assert field_normaliser(P) == pytest.approx(math.exp(2.0) / 25.0)


def test_zero_objects_give_zero() -> None:
    ego = np.array([[0.0, 4.0], [-10.0, 4.0]])
    vel = np.array([[25.0, 0.0], [25.0, 0.0]])
    assert platoon_risk(ego, vel, EMPTY, EMPTY) == 0.0
    np.testing.assert_array_equal(max_risk_per_vehicle(ego, vel, EMPTY, EMPTY), [0.0, 0.0])
    np.testing.assert_array_equal(field_at(ego, EMPTY, EMPTY, [25.0, 0.0]), [0.0, 0.0])


def test_known_value() -> None:
    # object 10 m behind the ego (same lane), closing at 10 m/s:
    # E = 1/10^2 * exp(0.05*10); normaliser = 1/5^2 * exp(0.05*40)  ->  r = 0.25 * exp(-1.5)
    r = platoon_risk([[0.0, 4.0]], [[25.0, 0.0]], [[-10.0, 4.0]], [[35.0, 0.0]])
    assert r == pytest.approx(0.25 * math.exp(-1.5), rel=1e-12)
    assert r == pytest.approx(0.05578254, rel=1e-6)


def test_saturates_at_one() -> None:
    # closer than d_min and closing faster than v_max -> clipped to exactly 1
    r = platoon_risk([[0.0, 0.0]], [[0.0, 0.0]], [[-3.0, 0.0]], [[60.0, 0.0]])
    assert r == 1.0


def test_ahead_of_closing_vehicle_larger_than_behind() -> None:
    # object (centre at origin) moving at +5 m/s relative to the observer
    obj = np.array([[0.0, 0.0]])
    vel = np.array([[30.0, 0.0]])
    pts = np.array([[15.0, 0.0], [-15.0, 0.0]])
    e = field_at(pts, obj, vel, [25.0, 0.0], P, obj_centre_offset=0.0)
    assert e[0] > e[1]
    assert e[0] / e[1] == pytest.approx(math.exp(2 * 0.05 * 5.0))  # exp(0.5) = 1.6487
    # a receding object (observer faster) reverses the asymmetry
    e2 = field_at(pts, obj, vel, [35.0, 0.0], P, obj_centre_offset=0.0)
    assert e2[0] < e2[1]


def test_closing_speed_sign_and_zero_at_source() -> None:
    v = closing_speed(
        [[10.0, 0.0], [0.0, 0.0], [0.0, 10.0]], [[0.0, 0.0]], [[5.0, 0.0]], [0.0, 0.0]
    )
    np.testing.assert_allclose(v[:, 0], [5.0, 0.0, 0.0])


@settings(max_examples=100, deadline=None)
@given(
    ox=st.floats(-100, 100),
    oy=st.floats(-10, 10),
    vx=st.floats(-40, 40),
    vy=st.floats(-5, 5),
    ex=st.floats(0, 40),
    angle=st.floats(0, 2 * math.pi),
)
def test_field_monotone_along_ray(
    ox: float, oy: float, vx: float, vy: float, ex: float, angle: float
) -> None:
    dists = np.linspace(0.1, 80.0, 60)
    u = np.array([math.cos(angle), math.sin(angle)])
    pts = np.array([ox, oy]) + dists[:, None] * u
    e = field_at(pts, [[ox, oy]], [[vx, vy]], [ex, 0.0], P, obj_centre_offset=0.0)
    assert np.all(np.diff(e) <= 1e-12 * e[:-1])  # constant inside d_min up to rounding
    beyond = dists > P.d_min
    assert np.all(np.diff(e[beyond]) < 0.0)


@settings(max_examples=100, deadline=None)
@given(
    n=st.integers(1, 6),
    m=st.integers(0, 12),
    seed=st.integers(0, 2**32 - 1),
)
def test_r_ris_in_unit_interval(n: int, m: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    ego = np.column_stack([rng.uniform(-50, 50, n), rng.integers(0, 3, n) * 4.0])
    ev = np.column_stack([rng.uniform(0, 40, n), rng.normal(0, 1, n)])
    obj = np.column_stack([rng.uniform(-80, 80, m), rng.uniform(-2, 10, m)])
    ov = np.column_stack([rng.uniform(-10, 60, m), rng.normal(0, 2, m)])
    per = max_risk_per_vehicle(ego, ev, obj, ov, P)
    r = platoon_risk(ego, ev, obj, ov, P)
    assert per.shape == (n,)
    assert np.all((per >= 0.0) & (per <= 1.0))
    assert 0.0 <= r <= 1.0
    assert r == pytest.approx(per.max() if m else 0.0)


def test_vectorised_matches_pointwise_and_reduce() -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform(-30, 30, (7, 2))
    obj = rng.uniform(-30, 30, (4, 2))
    ov = rng.uniform(-5, 35, (4, 2))
    ev = rng.uniform(0, 30, (7, 2))
    s = field_at(pts, obj, ov, ev, P, reduce="sum")
    mx = field_at(pts, obj, ov, ev, P, reduce="max")
    for p in range(7):
        single = np.array(
            [field_at(pts[p : p + 1], obj[i : i + 1], ov[i : i + 1], ev[p], P)[0] for i in range(4)]
        )
        assert s[p] == pytest.approx(single.sum())
        assert mx[p] == pytest.approx(single.max())


def test_bad_input_raises_config_error() -> None:
    with pytest.raises(ConfigError, match="d_min"):
        RiskFieldParams(d_min=0.0)
    with pytest.raises(ConfigError, match="reduce"):
        field_at([[0.0, 0.0]], [[1.0, 0.0]], [[0.0, 0.0]], [0.0, 0.0], P, reduce="mean")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="ego_vel"):
        field_at([[0.0, 0.0]] * 3, [[1.0, 0.0]], [[0.0, 0.0]], np.zeros((2, 2)), P)
    with pytest.raises(ConfigError, match="obj_pos"):
        field_at([[0.0, 0.0]], [1.0, 0.0, 3.0], [[0.0, 0.0]], [0.0, 0.0], P)


def test_plot_risk_field_writes_png(tmp_path) -> None:
    pos = np.array([[100.0, 4.0], [90.0, 4.0], [80.0, 4.0], [112.0, 8.0], [70.0, 0.0], [95.0, 6.0]])
    vel = np.array([[25.0, 0.0]] * 3 + [[20.0, 0.0], [30.0, 0.0], [24.0, -1.0]])
    mask = np.array([True, True, True, False, False, False])
    out = plot_risk_field(
        tmp_path / "risk.png",
        pos,
        vel,
        5.0,
        2.0,
        mask,
        3,
        4.0,
        (50.0, 150.0),
        [25.0, 0.0],
        P,
        resolution=0.5,
    )
    assert out.exists() and out.stat().st_size > 5000
