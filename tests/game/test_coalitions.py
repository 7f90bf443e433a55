"""Tests of physical sub-platoon detection (Eq. 20)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.game import detect_subplatoons, lane_of, same_subplatoon_links
from grdf.game.coalitions import _lane_values, subplatoon_count_frames
from grdf.sim.road import lane_index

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


@pytest.mark.parametrize("y", [float("nan"), float("inf"), [0.0, -float("inf")], "left"])
def test_lane_of_refuses_a_position_without_a_lane(y: object) -> None:
    # before: NaN was cast to int64's minimum (-9223372036854775808) with a RuntimeWarning
    with pytest.raises(ConfigError, match="y="):
        lane_of(y)  # type: ignore[arg-type]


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


def _eq20_by_hand(
    px: list[float], py: list[float], ox: list[float], oy: list[float]
) -> tuple[list[bool], tuple[tuple[int, ...], ...]]:
    """Eq. 20 and Section V's "no other vehicle between them", one pair at a time in plain
    Python: members k, k+1 stay together iff same lane (nearest centre; exactly on a lane
    line the lower index, grdf's one lane-of-y rule),
    |dx| < 30 m, |dy| < 1.5 m and no other vehicle or member of that lane strictly between."""

    def lane(y: float) -> int:
        return math.ceil(y / 4.0 - 0.5)

    links, groups = [], [[0]]
    for a in range(len(px) - 1):
        b = a + 1
        lo, hi = min(px[a], px[b]), max(px[a], px[b])
        blockers = list(zip(ox, oy)) + [(px[j], py[j]) for j in range(len(px)) if j not in (a, b)]
        between = any(lo < x < hi and lane(y) == lane(py[a]) for x, y in blockers)
        links.append(lane(py[a]) == lane(py[b]) and abs(px[a] - px[b]) < 30.0
                     and abs(py[a] - py[b]) < 1.5 and not between)  # fmt: skip
        if links[-1]:
            groups[-1].append(b)
        else:
            groups.append([b])
    return links, tuple(tuple(g) for g in groups)


# positions on a 0.5 m grid, gaps around the 30 m limit, offsets around the 1.5 m limit and
# the lane boundary (y = 2 m is lane 0): the boundaries of Eq. 20 are hit, not just sampled
_gap = st.sampled_from([-10.0, 5.0, 10.0, 29.5, 30.0, 30.5, 45.0])
_y = st.sampled_from([0.0, 0.5, 1.5, 2.0, 3.5, 4.0, 4.5, 5.5, 6.0, 8.0])


@settings(max_examples=300, deadline=None)
@given(
    gaps=st.lists(_gap, min_size=0, max_size=7),
    data=st.data(),
)
def test_subplatoons_equal_eq20_by_hand(gaps: list[float], data: st.DataObject) -> None:
    n = len(gaps) + 1
    px = [100.0]
    for g in gaps:
        px.append(px[-1] - g)  # a negative gap: the member overtook its predecessor
    py = data.draw(st.lists(_y, min_size=n, max_size=n))
    m = data.draw(st.integers(0, 6))
    ox = data.draw(st.lists(st.integers(-300, 260).map(lambda k: k / 2.0), min_size=m,
                            max_size=m))  # fmt: skip
    oy = data.draw(st.lists(_y, min_size=m, max_size=m))
    links, groups = _eq20_by_hand(px, py, ox, oy)
    assert detect_subplatoons(px, py, None, ox, oy) == groups
    assert same_subplatoon_links(px, py, None, ox, oy).tolist() == links


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 6), m=st.integers(0, 8), seed=st.integers(0, 2**32 - 1))
def test_count_frames_equal_detect_subplatoons_per_frame(n: int, m: int, seed: int) -> None:
    """All frames at once = detect_subplatoons frame by frame, on crowded random frames
    (members and others within a few metres and lanes, so that links break every way)."""
    rng = np.random.default_rng(seed)
    T = 12
    px = np.sort(rng.uniform(0.0, 60.0, (T, n)), axis=1)[:, ::-1]
    py = rng.choice([0.0, 4.0, 4.0, 5.7, 8.0, 2.0], (T, n))
    ox, oy = rng.uniform(-5.0, 65.0, (T, m)), rng.choice([0.0, 4.0, 4.3, 8.0, 6.0], (T, m))
    on = rng.random((T, m)) < 0.6
    level = rng.random((T, m)) < 0.3  # some exactly level with a member: not between
    ox[level] = px[np.nonzero(level)[0], rng.integers(0, n, int(level.sum()))]
    ox[~on] = np.nan  # what an inactive slot holds must not matter
    got = subplatoon_count_frames(px, py, ox, oy, on)
    want = [len(detect_subplatoons(px[t], py[t], None, ox[t, on[t]], oy[t, on[t]]))
            for t in range(T)]
    assert got.tolist() == want


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [("platoon_x", {"platoon_x": [100.0, np.nan, 80.0]}),
     ("platoon_x", {"platoon_x": [100.0, -np.inf, 80.0]}),
     ("platoon_y", {"platoon_y": [4.0, np.nan, 4.0]}),
     ("other_x", {"other_x": [np.nan], "other_y": [4.0]}),
     ("other_x", {"other_x": [np.inf], "other_y": [4.0]}),
     ("other_y", {"other_x": [85.0], "other_y": [np.nan]})],
)
def test_non_finite_positions_are_rejected(field: str, kwargs: dict[str, list[float]]) -> None:
    args = {"platoon_x": X, "platoon_y": Y} | kwargs
    with pytest.raises(ConfigError, match=f"^{field}="):
        detect_subplatoons(**args)  # type: ignore[arg-type]


def test_huge_finite_positions_whose_sum_overflows_are_accepted() -> None:
    # the cheap finiteness test is a sum; an overflow must fall back to the exact test
    assert detect_subplatoons([1.7e308, 1.7e308], [4.0, 4.0]) == ((0, 1),)


@pytest.mark.parametrize("kwargs", [{"x_lim": "30"}, {"y_lim": None}, {"x_lim": np.inf},
                                    {"platoon_x": ["a", "b", "c"]}, {"other_x": ["a"]}])
def test_wrong_types_are_config_errors(kwargs: dict[str, object]) -> None:
    args = {"platoon_x": X, "platoon_y": Y, "other_x": [85.0], "other_y": [4.0]} | kwargs
    with pytest.raises(ConfigError):
        detect_subplatoons(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize("lanes", [[0.2, 0.4, 0.4], [1, 1, np.nan], ["1", "1", "1"],
                                   [True, True, True]])
def test_lanes_must_be_integral(lanes: list[object]) -> None:
    with pytest.raises(ConfigError, match="^platoon_lane="):
        detect_subplatoons(X, Y, platoon_lane=lanes)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="^other_lane="):
        detect_subplatoons(X, Y, None, [85.0], [4.0], other_lane=lanes[-1:])  # type: ignore[arg-type]


def test_integral_float_lanes_are_accepted() -> None:
    assert detect_subplatoons(X, Y, platoon_lane=[1.0, 1.0, 2.0]) == ((0, 1), (2,))
    assert detect_subplatoons(X, Y, platoon_lane=np.array([1, 1, 1], np.int8)) == ((0, 1, 2),)


def _frames(t: int = 2, n: int = 3, m: int = 1) -> dict[str, np.ndarray]:
    return {"px": np.zeros((t, n)), "py": np.zeros((t, n)), "ox": np.zeros((t, m)),
            "oy": np.zeros((t, m)), "others": np.ones((t, m), bool)}


@pytest.mark.parametrize(
    ("changed", "shape", "field"),
    [(("py",), (2, 2), "py"), (("px", "py"), (2,), "px"), (("others",), (3, 1), "others"),
     (("ox",), (2, 2), "ox"), (("oy",), (2,), "oy"), (("px", "py"), (2, 9), "px")],
)
def test_count_frames_shape_errors_name_the_argument(changed: tuple[str, ...],
                                                     shape: tuple[int, ...], field: str) -> None:
    args = _frames()
    for name in changed:
        args[name] = np.zeros(shape, dtype=args[name].dtype)
    with pytest.raises(ConfigError, match=f"^{field}="):
        subplatoon_count_frames(**args)  # type: ignore[arg-type]


def test_count_frames_with_no_members_is_rejected_like_detect_subplatoons() -> None:
    with pytest.raises(ConfigError, match="^platoon_x="):
        detect_subplatoons([], [])
    with pytest.raises(ConfigError, match="^px="):
        subplatoon_count_frames(**_frames(n=0))  # type: ignore[arg-type]


@settings(max_examples=200, deadline=None)
@given(y=st.lists(st.floats(-1e6, 1e6) | st.sampled_from([-2.0, 2.0, 6.0, 1.999, 2.001, -0.0]),
                  max_size=30),
       width=st.sampled_from([3.5, 4.0, 3.75, 0.1]))
def test_lane_values_are_lane_index_as_floats(y: list[float], width: float) -> None:
    got = _lane_values(np.array(y, dtype=float), width)
    assert [int(v) for v in got] == lane_index(np.array(y, dtype=float), width).tolist()
    assert all(v == int(v) for v in got)
