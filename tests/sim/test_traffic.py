"""Background traffic: safe insertion at the window edges, initial placement."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.sim.config import DriverModel, RoadConfig
from grdf.sim.drivers import lane_members as members_of
from grdf.sim.road import Road
from grdf.sim.state import HDV, VehicleArrays
from grdf.sim.traffic import (
    INSERT_DECEL,
    INSERT_JAM,
    initial_positions,
    insertion_speed,
    lanes_to_top_up,
)

ROAD = Road(RoadConfig(lanes_count=3))


def lane_members(v: VehicleArrays, road: Road, lane: int) -> np.ndarray:
    """Who counts on the lane, by the default driver model's rules."""
    return members_of(v, road, lane, DriverModel())


def cars(*specs: tuple[float, float, float]) -> VehicleArrays:
    """HDVs of 5 m (1 m rear overhang) at (x, y, speed)."""
    v = VehicleArrays.empty(len(specs))
    for i, (x, y, speed) in enumerate(specs):
        v.active[i], v.kind[i], v.x[i], v.y[i], v.speed[i] = True, HDV, x, y, speed
        v.lane[i] = v.target_lane[i] = int(round(y / 4.0))
    return v


def test_insertion_behind_a_slower_leader_is_slowed() -> None:
    # Leader's rear bumper 35 m ahead of the newcomer's front bumper, at 20 m/s: the
    # newcomer may close at most sqrt(2 * 2 * (35 - 5)) = 10.95 m/s faster.
    v = cars((100.0 + 40.0, 4.0, 20.0))
    sp = insertion_speed(v, lane_members(v, ROAD, 1), 100.0, 40.0, min_gap=20.0)
    assert sp == pytest.approx(20.0 + np.sqrt(2 * INSERT_DECEL * (35.0 - INSERT_JAM)))
    assert insertion_speed(v, lane_members(v, ROAD, 1), 100.0, 25.0, 20.0) == 25.0


def test_insertion_ahead_of_a_faster_follower_needs_speed() -> None:
    # Follower's front bumper 25 m behind, at 30 m/s: the newcomer must go at least
    # 30 - sqrt(2 * 2 * 20) = 21.06 m/s.
    v = cars((100.0 - 30.0, 8.0, 30.0))
    lo = 30.0 - np.sqrt(2 * INSERT_DECEL * (25.0 - INSERT_JAM))
    members = lane_members(v, ROAD, 2)
    assert insertion_speed(v, members, 100.0, lo + 0.01, 20.0) == pytest.approx(lo + 0.01)
    assert insertion_speed(v, members, 100.0, lo - 0.01, 20.0) is None
    # ... which a slow leader 12 m ahead then forbids
    v2 = cars((100.0 - 30.0, 8.0, 30.0), (100.0 + 22.0, 8.0, 5.0))
    assert insertion_speed(v2, lane_members(v2, ROAD, 2), 100.0, 25.0, 10.0) is None
    # ... and gaps below min_gap are refused outright
    assert insertion_speed(v, lane_members(v, ROAD, 2), 100.0, 30.0, 26.0) is None


def test_a_car_changing_into_the_lane_occupies_it() -> None:
    # Lane index 2 (y = 7.5 m, body centre 3.5 m from lane 1's centre, outside its 3 m band)
    # but signalling lane 1: it blocks an insertion beside it in lane 1.
    v = cars((100.0, 7.5, 20.0))
    assert not lane_members(v, ROAD, 1)[0]
    v.target_lane[0] = 1
    assert lane_members(v, ROAD, 1)[0]
    assert insertion_speed(v, lane_members(v, ROAD, 1), 101.0, 20.0, 20.0) is None


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 150.0), st.floats(-500.0, 500.0), st.floats(-600.0, 600.0),
       st.integers(0, 2**32 - 1))
def test_initial_positions_any_interval(density: float, lo: float, hi: float, seed: int) -> None:
    """Any interval, also an empty or reversed one, gives sorted positions inside it, at
    least min_gap apart."""
    xs = initial_positions(np.random.default_rng(seed), density, lo, hi, min_gap=12.0)
    assert xs.ndim == 1
    if hi <= lo or density == 0:
        assert xs.size == 0
    else:
        assert np.all((xs >= lo) & (xs <= hi))
        assert np.all(np.diff(xs) >= 12.0 - 1e-9)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), lanes=st.integers(1, 6))
def test_lanes_to_top_up_equals_the_array_form(seed: int, lanes: int) -> None:
    """The plain-float loop against the deficit rule on arrays (quota - counts > 0, and u
    at most half the deficit capped at 1), ties included."""
    rng = np.random.default_rng(seed)
    quota = rng.choice([0.0, 0.5, 1.0, 2.0, 7.3, 12.0], lanes) + rng.choice([0.0, 0.25], lanes)
    counts = rng.integers(0, 14, lanes)
    deficit = quota - counts
    u = np.where(rng.random(lanes) < 0.3, np.minimum(1.0, deficit) * 0.5, rng.random(lanes))
    want = np.flatnonzero((deficit > 0) & ~(u > np.minimum(1.0, deficit) * 0.5))
    assert lanes_to_top_up(quota, counts, u) == want.tolist()
