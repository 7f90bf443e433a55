"""Tests of physical sub-platoon detection (Eq. 20)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.game import detect_subplatoons, index_from_configuration, lane_of, same_subplatoon_links

X = [100.0, 90.0, 80.0]
Y = [4.0, 4.0, 4.0]


def test_line_is_one_subplatoon() -> None:
    assert detect_subplatoons(X, Y) == ((0, 1, 2),)


def test_intruder_between_members_splits() -> None:
    # background vehicle at x=85 in lane 1 between members 1 (90) and 2 (80)
    assert detect_subplatoons(X, Y, None, [85.0], [4.3]) == ((0, 1), (2,))
    # between 0 and 1
    assert detect_subplatoons(X, Y, None, [95.0], [4.0]) == ((0,), (1, 2))


def test_vehicle_in_adjacent_lane_does_not_split() -> None:
    assert detect_subplatoons(X, Y, None, [85.0, 95.0], [0.0, 8.0]) == ((0, 1, 2),)


def test_lateral_offset_1_6_m_splits() -> None:
    # member 2 is 1.6 m off the lane centre line of the others: same lane by rounding, |dy| >= 1.5
    assert lane_of([4.0, 5.6]).tolist() == [1, 1]
    assert detect_subplatoons(X, [4.0, 4.0, 5.6]) == ((0, 1), (2,))
    assert detect_subplatoons(X, [4.0, 5.6, 4.0]) == ((0,), (1,), (2,))
    assert detect_subplatoons(X, [4.0, 4.0, 5.4]) == ((0, 1, 2),)  # 1.4 m < 1.5 m


def test_gap_31_m_splits_29_m_does_not() -> None:
    assert detect_subplatoons([100.0, 69.0, 59.0], Y) == ((0,), (1, 2))
    assert detect_subplatoons([100.0, 71.0, 61.0], Y) == ((0, 1, 2),)


def test_different_lanes_split_and_explicit_lanes() -> None:
    assert detect_subplatoons(X, [4.0, 0.0, 0.0]) == ((0,), (1, 2))
    # explicit lane arrays override the lanes derived from y
    assert detect_subplatoons(X, Y, [1, 1, 2]) == ((0, 1), (2,))
    assert detect_subplatoons(X, Y, None, [85.0], [4.0], [0]) == ((0, 1, 2),)


def test_overtaking_member_blocks() -> None:
    # member 2 is physically between 0 and 1 (it overtook member 1)
    assert detect_subplatoons([100.0, 80.0, 90.0], Y) == ((0,), (1, 2))


def test_single_vehicle_and_errors() -> None:
    assert detect_subplatoons([5.0], [0.0]) == ((0,),)
    assert same_subplatoon_links([5.0], [0.0]).shape == (0,)
    with pytest.raises(ConfigError, match="platoon_y"):
        detect_subplatoons(X, [0.0, 0.0])
    with pytest.raises(ConfigError, match="x_lim"):
        detect_subplatoons(X, Y, x_lim=0.0)
    with pytest.raises(ConfigError, match="platoon_x"):
        detect_subplatoons(list(range(9)), [0.0] * 9)


@settings(max_examples=100, deadline=None)
@given(n=st.integers(1, 8), m=st.integers(0, 10), seed=st.integers(0, 2**32 - 1))
def test_result_is_valid_configuration(n: int, m: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    px = 100.0 - np.cumsum(rng.uniform(5, 35, n))
    py = rng.integers(0, 3, n) * 4.0 + rng.normal(0, 0.8, n)
    ox = rng.uniform(-200, 100, m)
    oy = rng.integers(0, 3, m) * 4.0
    part = detect_subplatoons(px, py, None, ox, oy)
    index_from_configuration(part)  # raises if not a contiguous partition
    links = same_subplatoon_links(px, py, None, ox, oy)
    assert len(part) == 1 + int((~links).sum())
