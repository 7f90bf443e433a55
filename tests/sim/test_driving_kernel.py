"""grdf.sim.driving_kernel: the compiled neighbour queries and IDM pair terms give the NumPy
steps' answers and doubles, bit for bit, on random roads (several groups, equal positions,
signalled members, lanes out of range) and random drivers (highway-env's and Treiber's
IDM, standing and reversing speeds, missing vehicles)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from bits import same_doubles
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf import jit
from grdf.sim import driving_kernel as dk
from grdf.sim.config import DriverModel, RoadConfig
from grdf.sim.drivers import (
    Centres,
    DriverTable,
    abort_conflicting_changes,
    abort_conflicting_changes_numpy,
    driver_table,
    driver_table_numpy,
    lane_following,
    mobil_from_table,
    mobil_from_table_numpy,
    pair_terms,
    pair_terms_numpy,
    ramp_obstacle_acceleration,
    steering_cascade,
    steering_cascade_numpy,
)
from grdf.sim.idm import IDMParams
from grdf.sim.neighbours import (
    NONE,
    lane_occupancy,
    neighbours_in_lane,
    neighbours_in_lane_numpy,
    occupancy_arrays,
)
from grdf.sim.road import Road
from grdf.sim.state import VehicleArrays


def _road(rng: np.random.Generator, n: int, groups: int) -> tuple[Any, np.ndarray]:
    """An occupancy of ``n`` vehicles on 3 lanes of ``groups`` roads, some x repeated."""
    x = rng.uniform(0, 300, n)
    if n > 3:
        x[rng.integers(0, n, n // 3)] = x[0]  # equal keys: the sort's ties
        x[rng.integers(0, n, 1)] = np.nan  # on no lane, but asked about (NaN sorts last)
    y = rng.choice([0.0, 4.0, 8.0], n) + rng.uniform(-2.5, 2.5, n)
    active = rng.random(n) < 0.9
    group = rng.integers(0, groups, n) if groups > 1 else None
    extra_v = rng.integers(0, n, n // 4)
    extra = (rng.integers(0, 3, extra_v.size), extra_v)
    occ = lane_occupancy(x, y, active, np.array([0.0, 4.0, 8.0]), 4.0, np.full(3, -1.0),
                         np.full(3, 250.0), group=group, extra=extra)
    return occ, x


@settings(max_examples=80, deadline=None)
@given(n=st.integers(0, 60), groups=st.integers(1, 4), seed=st.integers(0, 2**31 - 1))
def test_compiled_neighbours_equal_numpy(n: int, groups: int, seed: int) -> None:
    assert jit.JIT
    rng = np.random.default_rng(seed)
    occ, x = _road(rng, n, groups)
    q = rng.integers(0, max(n, 1), 3 * n) if n else np.zeros(0, np.int64)
    lane = rng.integers(-2, 5, q.size)  # out of range too
    got, want = neighbours_in_lane(occ, lane, q, x), neighbours_in_lane_numpy(occ, lane, q, x)
    for a, b in zip(got, want):
        assert a.dtype == b.dtype == np.int64 and np.array_equal(a, b)


def test_the_neighbour_queries_find_vehicles_and_miss_some() -> None:
    """The random roads give both answers, and fronts at equal positions."""
    rng = np.random.default_rng(1)
    occ, x = _road(rng, 40, 2)
    q = np.repeat(np.arange(40), 3)
    f, r = neighbours_in_lane(occ, np.tile([0, 1, 2], 40), q, x)
    assert (f != NONE).any() and (f == NONE).any() and (r != NONE).any()
    assert (x[f[f != NONE]] == x[q[f != NONE]]).any()


def _vehicles(rng: np.random.Generator, n: int) -> VehicleArrays:
    v = VehicleArrays.empty(n)
    v.speed[:] = rng.choice([0.0, -0.0, 1e-3, 30.0], n) * rng.random(n) + rng.choice(
        [0.0, -0.0, 20.0], n)  # fmt: skip
    v.heading[:] = rng.normal(0.0, 0.05, n)
    v.target_speed[:] = rng.choice([0.0, -0.0, 25.0, 33.0, -5.0], n)
    v.length[:] = rng.uniform(4.0, 12.0, n)
    return v


def _params(rng: np.random.Generator, n: int) -> IDMParams:
    return IDMParams(rng.uniform(0.5, 3.0, n), -rng.uniform(1.0, 6.0, n), rng.uniform(0, 5, n),
                     rng.uniform(0.5, 2.0, n), rng.uniform(1.0, 6.0, n),
                     rng.choice([0.0, 5.0], n))  # fmt: skip


@settings(max_examples=80, deadline=None)
@given(n=st.integers(1, 40), rows=st.integers(0, 9), seed=st.integers(0, 2**31 - 1))
def test_compiled_pair_terms_equal_numpy_bit_for_bit(n: int, rows: int, seed: int) -> None:
    assert jit.JIT
    rng = np.random.default_rng(seed)
    v = _vehicles(rng, n)
    c = Centres(rng.uniform(0, 200, n), np.zeros(n))
    k = max(rows, 1)
    shape = (k, n) if rows else (n,)
    ego = np.where(rng.random(shape) < 0.15, NONE, rng.integers(0, n, shape))
    front = np.where(rng.random(shape) < 0.25, NONE, rng.integers(0, n, shape))
    p = _params(rng, n)
    got, want = pair_terms(v, c, ego, front, p), pair_terms_numpy(v, c, ego, front, p)
    for a, b in zip(got, want):
        assert a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_scalar_constants_and_the_treiber_floor() -> None:
    """Scalar IDM constants broadcast as in NumPy; a leader pulling away fast gives
    Treiber's floored desired gap (c = 0) another acceleration than highway-env's."""
    rng = np.random.default_rng(5)
    v = _vehicles(rng, 12)
    v.speed[:] = 20.0
    v.speed[1::2] = 35.0  # the fronts pull away
    c = Centres(np.arange(12) * 15.0, np.zeros(12))
    ego, front = np.arange(0, 12, 2), np.arange(1, 12, 2)
    out = {}
    for offset in (0.0, 5.0):
        p = IDMParams(1.5, -3.0, 2.0, 1.5, 4.0, offset)
        got, want = pair_terms(v, c, ego, front, p), pair_terms_numpy(v, c, ego, front, p)
        assert got[0].tobytes() == want[0].tobytes() and got[1].tobytes() == want[1].tobytes()
        out[offset] = got[0]
    assert not np.array_equal(out[0.0], out[5.0])


def test_the_plain_python_loops_equal_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernels' source itself (not its compiled code) against the NumPy steps."""
    rng = np.random.default_rng(9)
    for name in ("_less", "_search", "_maximum", "_idm", "_desired_gap", "_neighbour", "_pair"):
        fn = getattr(dk, name)
        assert hasattr(fn, "py_func")
        monkeypatch.setattr(dk, name, fn.py_func)
    occ, x = _road(rng, 30, 2)
    q, lane = rng.integers(0, 30, 60), rng.integers(-1, 4, 60)
    got = dk.neighbours_loop.py_func(occupancy_arrays(occ), lane, q, x)  # type: ignore[attr-defined]
    for a, b in zip(got, neighbours_in_lane_numpy(occ, lane, q, x)):
        assert np.array_equal(a, b)
    v, p = _vehicles(rng, 20), _params(rng, 20)
    c = Centres(rng.uniform(0, 200, 20), np.zeros(20))
    ego = np.where(rng.random((3, 20)) < 0.2, NONE, rng.integers(0, 20, (3, 20)))
    front = np.where(rng.random((3, 20)) < 0.2, NONE, rng.integers(0, 20, (3, 20)))
    got = dk.pair_loop.py_func(ego, front, (v.speed, v.heading, v.target_speed, c.x, v.length),  # type: ignore[attr-defined]
                               np.array([np.broadcast_to(f, (20,)) for f in p]))
    for a, b in zip(got, pair_terms_numpy(v, c, ego, front, p)):
        assert a.tobytes() == b.tobytes()


def test_without_numba_the_numpy_steps_run(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(2)
    occ, x = _road(rng, 20, 1)
    q, lane = np.arange(20), np.zeros(20, np.int64)
    want = neighbours_in_lane(occ, lane, q, x)
    monkeypatch.setattr(dk, "neighbours_loop", None)  # (would fail if called)
    monkeypatch.setattr(dk, "pair_loop", None)
    monkeypatch.setattr(jit, "JIT", False)
    got = neighbours_in_lane(occ, lane, q, x)
    assert all(np.array_equal(a, b) for a, b in zip(got, want))
    v = _vehicles(rng, 20)
    c = Centres(x, np.zeros(20))
    acc, _ = pair_terms(v, c, q, want[0], _params(rng, 20))
    assert acc.shape == (20,)


def test_overlapping_pairs_meet_the_distance_floor() -> None:
    """Gaps within 1 cm of -c (wrecks overlapping) divide by highway-env's not_zero floor."""
    n = 8
    v = _vehicles(np.random.default_rng(3), n)
    v.length[:] = 5.0
    offset = np.array([5.0, 5.0, 0.0, 0.0] * 2)
    ego, front = np.arange(0, n, 2), np.arange(1, n, 2)
    # the fronts' centres 5 m ahead minus the wanted gap: gap = -c + (0.004, -0.003, ...)
    wanted = -offset[ego] + np.array([0.004, -0.003, 0.002, -0.0])
    x = np.zeros(n)
    x[front] = x[ego] + 5.0 + wanted
    p = IDMParams(1.5, -3.0, 2.0, 1.5, 4.0, offset[ego])
    c = Centres(x, np.zeros(n))
    got, want = pair_terms(v, c, ego, front, p), pair_terms_numpy(v, c, ego, front, p)
    assert np.all(np.abs(want[1] + offset[ego]) < 0.01)
    assert got[0].tobytes() == want[0].tobytes()


def _mobil_scene(rng: np.random.Generator, n: int) -> tuple[VehicleArrays, DriverTable,
                                                            np.ndarray]:  # fmt: skip
    """Slots on 3 lanes and a ramp, with random drivers (some forcing) and a random table."""
    v = _vehicles(rng, n)
    v.x[:] = rng.uniform(0.0, 700.0, n)
    v.lane[:] = rng.integers(0, 4, n)
    v.max_braking_imposed[:] = rng.uniform(0.0, 4.0, n)
    v.forced_decel[:] = np.where(rng.random(n) < 0.5, 0.0, rng.uniform(0.5, 4.0, n))
    v.held[:] = rng.uniform(0.0, 10.0, n)
    v.forced_patience[:] = rng.uniform(0.0, 10.0, n)
    v.forced_gap[:] = rng.uniform(0.0, 5.0, n)
    v.comfort_acc_min[:] = -rng.uniform(1.0, 5.0, n)
    v.politeness[:] = rng.choice([0.0, 0.1, 0.5], n)
    v.min_acc_gain[:] = rng.choice([0.0, 0.1, 0.2], n)
    front = np.where(rng.random((3, n)) < 0.3, NONE, rng.integers(0, n, (3, n)))
    rear = np.where(rng.random((3, n)) < 0.3, NONE, rng.integers(0, n, (3, n)))
    acc = rng.normal(0.0, 2.0, (9, n))
    acc[rng.random((9, n)) < 0.2] = 0.0  # ties with the thresholds
    gap = rng.normal(8.0, 10.0, (9, n))
    me = np.flatnonzero(rng.random(n) < 0.7)
    return v, DriverTable(front, rear, acc, gap), me


@settings(max_examples=100, deadline=None)
@given(n=st.integers(1, 40), seed=st.integers(0, 2**31 - 1), ramp=st.booleans(),
       acceptance=st.booleans(), everyone=st.booleans())  # fmt: skip
def test_compiled_mobil_equals_numpy(n: int, seed: int, ramp: bool, acceptance: bool,
                                     everyone: bool) -> None:
    assert jit.JIT
    rng = np.random.default_rng(seed)
    v, table, me = _mobil_scene(rng, n)
    road = Road(RoadConfig(lanes_count=3, ramp=ramp, merge_start=200.0))
    model = DriverModel(gap_acceptance=acceptance, min_change_gap=float(rng.uniform(0, 3)))
    if everyone:  # all slots decide (me None)
        got = mobil_from_table(v, road, table, model)
        want = mobil_from_table_numpy(v, road, table, model)
    else:
        cols = DriverTable(*(a[:, me] for a in table))
        got = mobil_from_table(v, road, cols, model, me)
        want = mobil_from_table_numpy(v, road, cols, model, me)
    assert got.dtype == want.dtype and np.array_equal(got, want)


def test_the_mobil_scenes_change_lanes_both_ways_and_by_force() -> None:
    seen: set[int] = set()
    forced = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        v, table, _ = _mobil_scene(rng, 30)
        road = Road(RoadConfig(lanes_count=3, ramp=True, merge_start=200.0))
        model = DriverModel()
        new = mobil_from_table_numpy(v, road, table, model)
        seen |= set((new - v.lane).tolist())
        nofo = v.copy()
        nofo.forced_decel[:] = 0.0
        forced += int((mobil_from_table_numpy(nofo, road, table, model) != new).sum())
    assert seen == {-1, 0, 1} and forced > 0


@settings(max_examples=100, deadline=None)
@given(n=st.integers(1, 40), seed=st.integers(0, 2**31 - 1), groups=st.integers(1, 3),
       separate=st.booleans())  # fmt: skip
def test_compiled_abort_rule_equals_numpy(n: int, seed: int, groups: int,
                                          separate: bool) -> None:
    assert jit.JIT
    rng = np.random.default_rng(seed)
    v = _vehicles(rng, n)
    v.lane[:] = rng.integers(0, 3, n)
    v.target_lane[:] = np.clip(v.lane + rng.integers(-1, 2, n), 0, 2)
    p = _params(rng, n)
    for name, field in zip(("comfort_acc_max", "comfort_acc_min", "jam_distance",
                            "time_headway", "delta", "gap_offset"), p):  # fmt: skip
        getattr(v, name)[:] = field
    x = rng.uniform(0.0, 80.0, n)
    x[rng.random(n) < 0.1] = np.nan
    c = Centres(x, np.zeros(n))
    group = rng.integers(0, groups, n) if groups > 1 else None
    changing = np.flatnonzero(rng.random(n) < 0.5)
    others = np.flatnonzero(rng.random(n) < 0.6) if separate else None
    got = abort_conflicting_changes(v, c, changing, group, others)
    want = abort_conflicting_changes_numpy(v, c, changing, group, others)
    assert got.dtype == want.dtype and np.array_equal(got, want)


def test_the_abort_scenes_abort_some_changes() -> None:
    hits = 0
    for seed in range(10):
        rng = np.random.default_rng(seed)
        v = _vehicles(rng, 30)
        v.lane[:] = rng.integers(0, 3, 30)
        v.target_lane[:] = np.clip(v.lane + rng.integers(-1, 2, 30), 0, 2)
        c = Centres(rng.uniform(0.0, 80.0, 30), np.zeros(30))
        got = abort_conflicting_changes_numpy(v, c, np.arange(30), None, None)
        hits += int(got.sum())
    assert 0 < hits < 300


def test_the_abort_rule_at_the_desired_gap() -> None:
    """Others placed just inside and just beyond each changer's desired gap (its IDM's
    s*, with the heading-projected closing speed): the compiled rule splits them as NumPy."""
    from grdf.sim.idm import desired_gap

    rng = np.random.default_rng(4)
    n = 20  # changers 0..9 in lane 0 to lane 1, others 10..19 changing from 2 to 1
    v = _vehicles(rng, n)
    v.heading[:] = rng.uniform(-0.4, 0.4, n)
    v.lane[:10], v.target_lane[:10] = 0, 1
    v.lane[10:], v.target_lane[10:] = 2, 1
    v.length[:] = 5.0
    e, o = np.arange(10), np.arange(10, 20)
    dv = v.speed[e] - v.speed[o] * np.cos(v.heading[o] - v.heading[e])
    s_star = desired_gap(v.speed[e], dv, v.idm(e))
    x = np.zeros(n)
    x[e] = np.arange(10) * 1000.0  # one pair per kilometre
    x[o] = x[e] + 5.0 + s_star + np.where(np.arange(10) % 2 == 0, -1e-6, 1e-6)
    c = Centres(x, np.zeros(n))
    got = abort_conflicting_changes(v, c, e, None, o)
    want = abort_conflicting_changes_numpy(v, c, e, None, o)
    assert np.array_equal(got, want) and want.tolist() == [True, False] * 5


@settings(max_examples=80, deadline=None)
@given(n=st.integers(1, 30), seed=st.integers(0, 2**31 - 1), scalar=st.booleans())
def test_compiled_ramp_obstacle_equals_numpy(n: int, seed: int, scalar: bool) -> None:
    rng = np.random.default_rng(seed)
    v = _vehicles(rng, n)
    c = Centres(rng.uniform(400.0, 560.0, n), np.zeros(n))  # up to past the end at 550 m
    idx = np.flatnonzero(rng.random(n) < 0.7)
    p = IDMParams(1.5, -3.0, 2.0, 1.5, 4.0, float(rng.choice([0.0, 5.0]))) if scalar else \
        _params(rng, idx.size)  # fmt: skip
    got = ramp_obstacle_acceleration(v, c, idx, 550.0, p)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(jit, "JIT", False)
        want = ramp_obstacle_acceleration(v, c, idx, 550.0, p)
    assert got.dtype == want.dtype and got.tobytes() == want.tobytes()


@settings(max_examples=80, deadline=None)
@given(n=st.integers(1, 30), seed=st.integers(0, 2**31 - 1), dt=st.sampled_from([0.0, 1 / 15, 0.5]),
       per_vehicle=st.booleans())  # fmt: skip
def test_compiled_steering_equals_numpy(n: int, seed: int, dt: float, per_vehicle: bool) -> None:
    rng = np.random.default_rng(seed)
    y = rng.normal(4.0, 3.0, n)
    heading = rng.choice([0.0, -0.0, np.pi, -np.pi, 3.0], n) * rng.random(n)
    speed = rng.choice([0.0, -0.0, 1e-2, -1e-2, 5e-3, -3.0, 30.0], n) * rng.choice([1.0, 0.5], n)
    y_target = rng.choice([0.0, 4.0, 8.0], n)
    wheelbase = rng.uniform(2.5, 3.5, n)
    lim = rng.uniform(0.1, 1.2, n) if per_vehicle else float(np.pi / 3)
    args = (y, heading, speed, y_target, wheelbase, lim, dt, float(rng.uniform(0.2, 1.0)))
    got, want = steering_cascade(*args), steering_cascade_numpy(*args)
    assert got.dtype == want.dtype and got.tobytes() == want.tobytes()


def test_the_steering_cases_saturate_and_wrap() -> None:
    rng = np.random.default_rng(0)
    n = 200
    y, heading = rng.normal(4.0, 3.0, n), rng.uniform(-3.1, 3.1, n)
    speed = rng.choice([0.0, 5e-3, 30.0], n)
    out = steering_cascade_numpy(y, heading, speed, np.full(n, 4.0), np.full(n, 3.0), 0.5,
                                 1 / 15, 0.5)
    assert (np.abs(out) == 0.5).any() and (np.abs(out) < 0.5).any()


def _slots_on_road(rng: np.random.Generator, n: int, groups: int) -> tuple[Any, ...]:
    """Vehicles with random drivers on the occupancy of :func:`_road` (their body centres)."""
    occ, x = _road(rng, n, groups)
    v = _vehicles(rng, n)
    for name, field in zip(("comfort_acc_max", "comfort_acc_min", "jam_distance",
                            "time_headway", "delta", "gap_offset"), _params(rng, n)):  # fmt: skip
        getattr(v, name)[:] = field
    v.lane[:] = rng.integers(0, 3, n)
    return v, occ, Centres(x, np.zeros(n))


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 40), groups=st.integers(1, 3), seed=st.integers(0, 2**31 - 1),
       everyone=st.booleans())  # fmt: skip
def test_compiled_driver_table_equals_numpy(n: int, groups: int, seed: int,
                                            everyone: bool) -> None:
    rng = np.random.default_rng(seed)
    v, occ, c = _slots_on_road(rng, n, groups)
    idx = None if everyone else np.flatnonzero(rng.random(n) < 0.6)
    got, want = driver_table(v, occ, c, idx), driver_table_numpy(v, occ, c, idx)
    for name, a, b in zip(DriverTable._fields, got, want):
        assert same_doubles(a, b), name


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 40), groups=st.integers(1, 3), seed=st.integers(0, 2**31 - 1))
def test_compiled_lane_following_equals_numpy(n: int, groups: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    v, occ, c = _slots_on_road(rng, n, groups)
    me = rng.integers(0, n, 2 * n)
    lane = rng.integers(-1, 4, me.size)
    got = lane_following(v, occ, c, me, lane)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(jit, "JIT", False)
        want = lane_following(v, occ, c, me, lane)
    for a, b in zip(got, want):
        assert same_doubles(a, b)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 40), seed=st.integers(0, 2**31 - 1), dt=st.sampled_from([1 / 15, 0.1, 0.5]))
def test_compiled_integration_equals_numpy(n: int, seed: int, dt: float) -> None:
    from grdf.sim.step import MAX_SPEED, integrate, integrate_numpy

    rng = np.random.default_rng(seed)
    v = _vehicles(rng, n)
    v.speed[rng.random(n) < 0.2] = MAX_SPEED + rng.uniform(-1.0, 3.0)  # over the cap
    v.accel[:] = rng.choice([0.0, -0.0, 3.0, -9.0, -400.0, 6.0], n)  # and reversing ones
    v.steering[:] = rng.normal(0.0, 0.2, n)
    v.wheelbase[:] = rng.choice([3.0, 0.0, 1e-4], n)
    v.rear_overhang[:] = rng.uniform(0.5, 1.5, n)
    v.x[:], v.y[:] = rng.uniform(0.0, 500.0, n), rng.uniform(-2.0, 10.0, n)
    v.timer[:], v.held[:] = rng.uniform(0.0, 3.0, n), rng.uniform(0.0, 3.0, n)
    v.forced_below[:] = rng.uniform(0.0, 1.0, n)
    a, b = v.copy(), v.copy()
    integrate(a, dt)
    integrate_numpy(b, dt)
    for name in ("x", "y", "heading", "speed", "accel", "xc", "yc", "timer", "held"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert np.array_equal(a.x == v.x, v.speed == 0.0)  # (the moving ones moved)


@settings(max_examples=80, deadline=None)
@given(n=st.integers(0, 50), groups=st.integers(1, 3), seed=st.integers(0, 2**31 - 1),
       per_vehicle=st.booleans())  # fmt: skip
def test_compiled_occupancy_equals_numpy(n: int, groups: int, seed: int,
                                         per_vehicle: bool) -> None:
    from grdf.sim.neighbours import lane_occupancy_numpy

    rng = np.random.default_rng(seed)
    x = rng.uniform(-20.0, 300.0, n)
    x[rng.random(n) < 0.1] = np.nan
    x[rng.random(n) < 0.2] = 100.0  # ties
    y = rng.choice([0.0, 4.0, 8.0, 12.0], n) + rng.uniform(-3.0, 3.0, n)
    active = rng.random(n) < 0.85
    margin = rng.uniform(0.0, 2.0, n) if per_vehicle else 1.0
    group = rng.integers(0, groups, n) if groups > 1 else None
    ev = rng.integers(0, max(n, 1), n // 3) if n else np.zeros(0, np.int64)
    extra = (rng.integers(0, 4, ev.size), ev)
    args = (x, y, active, np.array([0.0, 4.0, 8.0, 12.0]), 4.0, np.array([-np.inf, 0.0, 0.0, 50.0]),
            np.array([np.inf, 250.0, np.inf, 150.0]), margin, group, extra)
    got, want = lane_occupancy(*args), lane_occupancy_numpy(*args)
    for name in ("keys", "vehicle", "lane", "member"):
        a, b = getattr(got, name), getattr(want, name)
        assert same_doubles(a, b), name
