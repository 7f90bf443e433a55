"""The one lane-of-y rule (grdf.sim.road.lane_index) and the road's lane queries."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.game.coalitions import lane_of
from grdf.sim.config import RoadConfig
from grdf.sim.road import Road, lane_index


@settings(max_examples=200, deadline=None)
@given(st.floats(-20.0, 40.0, allow_nan=False), st.sampled_from([3.0, 3.5, 4.0, 5.0]))
def test_lane_index_is_the_nearest_centre(y: float, w: float) -> None:
    k = int(lane_index(y, w))
    assert abs(y - k * w) <= 0.5 * w + 1e-12  # no other centre is nearer ...
    assert abs(y - (k - 1) * w) >= abs(y - k * w) and abs(y - (k + 1) * w) >= abs(y - k * w)


@given(st.integers(-3, 6), st.sampled_from([3.0, 4.0, 5.0]))
def test_exact_half_lanes_go_to_the_lower_index(k: int, w: float) -> None:
    y = (k + 0.5) * w  # exactly on the line between lanes k and k + 1
    assert int(lane_index(y, w)) == k
    assert int(lane_of(y, w)) == k  # the game layer uses the same rule
    assert int(lane_index(y + 1e-9, w)) == k + 1


def test_closest_lane_respects_the_ramp() -> None:
    road = Road(RoadConfig(lanes_count=3, ramp=True, ramp_start=0.0, merge_start=100.0,
                           merge_length=200.0))
    y = np.array([12.0, 12.0, 10.0])
    x = np.array([150.0, 400.0, 400.0])  # on the ramp; beyond its end; beyond, half-way
    assert road.closest_lane(x, y).tolist() == [3, 2, 2]
