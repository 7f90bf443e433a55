"""Lattice planner: candidate choice, dynamic stability checker, collisions, no NaN."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.planning import (
    Decision,
    FollowTarget,
    FrenetState,
    LatticeParams,
    PlanResult,
    Surroundings,
    check_collisions,
    plan,
    plan_batch,
    predict_boxes,
    predict_constant_accel,
    predict_lateral,
    starts_behind,
)

P = LatticeParams()
TOL = 1e-6


def _cars(*rows: tuple[float, float, float]) -> Surroundings:
    """Surroundings from (x, y, vx) rows, 5 m x 2 m, no lateral speed or accel."""
    a = np.array(rows, dtype=float).reshape(-1, 3)
    n = a.shape[0]
    z = np.zeros(n)
    return Surroundings(a[:, 0], a[:, 1], a[:, 2], z, z, np.full(n, 5.0), np.full(n, 2.0))


def _assert_within_limits(r: PlanResult, p: LatticeParams = P) -> None:
    """The chosen (non-emergency) trajectory obeys every limit of the checker."""
    assert np.all(r.s_d >= -TOL)
    assert np.all(r.s_dd <= p.max_accel + TOL) and np.all(r.s_dd >= -p.max_decel - TOL)
    jerk = np.diff(r.s_dd) / np.diff(r.t)
    moving = (r.s_d[1:] > 1e-9) & (r.s_d[:-1] > 1e-9)  # a braking car's accel drops at the stop
    assert np.all(np.abs(jerk[moving]) <= p.max_jerk + 1e-3)
    v = np.maximum(np.hypot(r.s_d, r.d_d), p.speed_floor)
    a_lat = (r.s_d * r.d_dd - r.d_d * r.s_dd) / v
    assert np.all(np.abs(a_lat) <= p.max_lat_accel + TOL)


def test_empty_road_lane_change_reaches_target() -> None:
    r = plan(FrenetState(0.0, 25.0, 0.0, 4.0, 0.0, 0.0), Decision(8.0, 25.0), Surroundings.empty())
    assert not r.emergency and r.reason == "ok"
    assert r.n_candidates > r.n_feasible > 0
    assert r.d[-1] == pytest.approx(8.0, abs=1e-9)
    assert r.d_d[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.abs(r.s_d - 25.0) < 1e-9)  # keeps the reference speed exactly
    assert r.t[-1] == pytest.approx(P.t_max)
    _assert_within_limits(r)
    # the 2 s lane change breaks the 4 m/s^2 lateral limit (peak 5.77), the 4 s one is chosen
    assert np.argmax(r.d >= 8.0 - 1e-9) * P.dt == pytest.approx(4.0)


def test_stops_behind_stopped_vehicle_in_own_lane() -> None:
    obstacle = _cars((100.0, 4.0, 0.0))
    r = plan(FrenetState(0.0, 25.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 25.0), obstacle)
    assert not r.emergency
    front = r.s + P.ego_length - P.rear_overhang
    assert front.max() < 100.0 - P.rear_overhang - P.margin_lon
    assert r.s_d[-1] == pytest.approx(0.0, abs=1e-6)
    _assert_within_limits(r)


def test_changes_lane_around_stopped_vehicle() -> None:
    obstacle = _cars((100.0, 4.0, 0.0))
    r = plan(FrenetState(0.0, 25.0, 0.0, 4.0, 0.0, 0.0), Decision(0.0, 25.0), obstacle)
    assert not r.emergency
    assert r.d[-1] == pytest.approx(0.0, abs=1e-9)
    assert r.s[-1] > 150.0 and r.s_d.min() > 20.0


def test_following_ends_near_the_gap() -> None:
    lead = FollowTarget(s=30.0, speed=20.0, accel=0.0, gap=10.0)
    others = _cars((30.0, 4.0, 20.0))
    r = plan(FrenetState(0.0, 22.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 20.0, lead), others)
    assert not r.emergency and r.follow_feasible
    s_lead_end = 30.0 + 20.0 * P.t_max
    assert abs(r.s[-1] - (s_lead_end - 10.0)) < 3.0
    assert r.s_d[-1] == pytest.approx(20.0, abs=0.5)


def test_stop_decision() -> None:
    r = plan(FrenetState(0.0, 15.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 15.0, stop_s=60.0),
             Surroundings.empty())  # fmt: skip
    assert not r.emergency
    assert r.s[-1] <= 60.0 + 1e-6 and r.s_d[-1] < 0.5


def test_boxed_in_gives_emergency_braking() -> None:
    # a stopped car 12 m ahead at 25 m/s and walls in both neighbouring lanes
    walls = [(x, y, 0.0) for x in np.arange(-20.0, 80.0, 7.0) for y in (0.0, 8.0)]
    others = _cars((12.0, 4.0, 0.0), *walls)
    r = plan(FrenetState(0.0, 25.0, 0.0, 4.3, 0.0, 0.0), Decision(0.0, 25.0), others)
    assert r.emergency and r.n_feasible == 0 and "no feasible candidate" in r.reason
    assert r.cost == np.inf
    for arr in (r.s, r.s_d, r.s_dd, r.d, r.d_d, r.d_dd):
        assert np.all(np.isfinite(arr))
    assert r.s_dd.min() == pytest.approx(-P.emergency_decel)  # as hard as the car can
    assert np.all(np.diff(r.s_d) <= 1e-12) and r.s_d[-1] == 0.0
    assert r.d[-1] == pytest.approx(4.0, abs=1e-9)  # back to the current lane centre


def test_followers_behind_in_own_lane_are_ignored() -> None:
    # a fast car right behind in the ego lane would "hit" a braking ego: not the ego's problem
    others = _cars((-6.0, 4.0, 30.0), (60.0, 4.0, 0.0))
    r = plan(FrenetState(0.0, 20.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 20.0), others)
    assert not r.emergency


def test_constant_accel_prediction_stops_and_never_reverses() -> None:
    t = np.linspace(0.0, 8.0, 41)
    pos, vel, acc = predict_constant_accel(np.array([0.0]), np.array([10.0]), np.array([-5.0]), t)
    assert pos[-1, 0] == pytest.approx(10.0)  # stops after 2 s, 10 m
    assert vel.min() == 0.0 and np.all(np.diff(pos[:, 0]) >= 0.0)
    assert acc[-1, 0] == 0.0


def test_collision_check_finds_overlap() -> None:
    t = np.array([0.0, 1.0])
    others = _cars((10.0, 0.0, 0.0))
    boxes = predict_boxes(others, t, P)
    s = np.array([[0.0, 8.0], [0.0, 0.0]])
    d = np.zeros((2, 2))
    collide, risk = check_collisions(s, d, np.ones((2, 2)), np.zeros((2, 2)), boxes, P)
    assert collide.tolist() == [True, False]
    assert risk[1] == pytest.approx(1.0 / (10.0 - 5.0 + 1.0))


@pytest.mark.parametrize(
    "kw",
    [
        {"horizons": ()},
        {"horizons": (0.0, 4.0)},
        {"dt": 0.0},
        {"horizons": (2.05,)},
        {"max_accel": -1.0},
        {"w_comfort": -0.1},
        {"max_heading": 2.0},
    ],
)
def test_bad_params_raise(kw: dict) -> None:
    with pytest.raises(ConfigError):
        LatticeParams(**kw)


def test_non_finite_inputs_raise() -> None:
    with pytest.raises(ConfigError):
        plan(FrenetState(0.0, np.nan, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 25.0),
             Surroundings.empty())  # fmt: skip
    bad = _cars((10.0, 4.0, 1.0))._replace(ax=np.array([np.inf]))
    with pytest.raises(ConfigError):
        plan(FrenetState(0.0, 20.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 25.0), bad)


@pytest.mark.parametrize("decision, field", [
    (Decision(12.5, 25.0), "decision.target_d"),  # 3 lanes of 4 m: [-2, 10] m
    (Decision(-2.5, 25.0), "decision.target_d"),
    (Decision(4.0, -0.1), "decision.ref_speed"),
])
def test_a_target_off_the_road_or_a_negative_speed_is_refused(decision: Decision,
                                                              field: str) -> None:
    state = FrenetState(0.0, 20.0, 0.0, 4.0, 0.0, 0.0)
    for run in (lambda: plan(state, decision, Surroundings.empty()),
                lambda: plan_batch([(state, decision, Surroundings.empty())])):
        with pytest.raises(ConfigError) as info:
            run()
        assert info.value.field == field
    # the road's edges themselves are allowed, and a fourth lane moves the upper one
    plan(state, Decision(10.0, 0.0), Surroundings.empty())
    plan(state, Decision(-2.0, 25.0), Surroundings.empty())
    if field == "decision.target_d" and decision.target_d > 0:
        plan(state, decision, Surroundings.empty(), LatticeParams(lanes_count=4))


def test_params_of_another_type_are_refused() -> None:
    state = FrenetState(0.0, 20.0, 0.0, 4.0, 0.0, 0.0)
    request = (state, Decision(4.0, 25.0), Surroundings.empty())
    with pytest.raises(ConfigError, match="params='int' is not allowed: a LatticeParams"):
        plan(*request, 3)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="params='int' is not allowed: a LatticeParams"):
        plan_batch([request], 3)  # type: ignore[arg-type]


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=100, deadline=None)
@given(
    n=st.integers(0, 30),
    seed=st.integers(0, 2**32 - 1),
    v0=st.floats(0.0, 35.0),
    a0=st.floats(-6.0, 3.0),
    d0=st.floats(-1.0, 9.0),
    dd0=st.floats(-1.5, 1.5),
    target=st.sampled_from([0.0, 4.0, 8.0]),
    follow=st.booleans(),
)
def test_random_surroundings_never_give_nan(
    n: int, seed: int, v0: float, a0: float, d0: float, dd0: float, target: float, follow: bool
) -> None:
    rng = np.random.default_rng(seed)
    others = Surroundings(
        rng.uniform(-100.0, 200.0, n),
        rng.uniform(-1.0, 9.0, n),
        rng.uniform(0.0, 35.0, n),
        rng.normal(0.0, 1.0, n),
        rng.uniform(-8.0, 3.0, n),
        rng.uniform(3.0, 12.0, n),
        rng.uniform(1.5, 2.6, n),
    )
    lead = FollowTarget(float(rng.uniform(5, 60)), float(rng.uniform(0, 35)),
                        float(rng.uniform(-8, 2)), 10.0) if follow else None  # fmt: skip
    state = FrenetState(0.0, v0, a0, d0, dd0, 0.0)
    r = plan(state, Decision(target, float(rng.uniform(0, 35)), lead), others)
    for arr in (r.t, r.s, r.s_d, r.s_dd, r.d, r.d_d, r.d_dd):
        assert arr.shape == r.t.shape and np.all(np.isfinite(arr))
    assert np.isfinite(r.cost) != r.emergency
    assert 0 <= r.n_feasible <= r.n_candidates
    if not r.emergency:
        _assert_within_limits(r)
        # re-check the chosen path against the predictions: collision-free
        boxes = predict_boxes(others, r.t, P)
        front = others.x - P.rear_overhang + others.length
        keep = ~(
            (front < state.s - P.rear_overhang)
            & (np.abs(others.y - d0) < 0.5 * (others.width + P.ego_width) + P.margin_lat)
        )
        kept = np.flatnonzero(keep)
        boxes = boxes.select(kept)
        rest = others.select(kept)
        # vehicles starting behind the ego count only where the ego leaves its lane
        hit, _ = check_collisions(r.s[None], r.d[None], r.s_d[None], r.d_d[None], boxes, P,
                                  starts_behind(state, rest, P))  # fmt: skip
        assert not hit[0]


# --- regressions of the platoon stopping on an empty lane in the simulator -------------


def _car(x: float, y: float, vx: float, vy: float = 0.0, ax: float = 0.0) -> Surroundings:
    """One 5 m x 2 m vehicle."""
    a = np.array
    return Surroundings(a([x]), a([y]), a([vx]), a([vy]), a([ax]), a([5.0]), a([2.0]))


def _join(*cars: Surroundings) -> Surroundings:
    return Surroundings(*(np.concatenate(f) for f in zip(*(c[:7] for c in cars))))


EGO = FrenetState(0.0, 25.0, 0.0, 4.0, 0.0, 0.0)


def test_lateral_prediction_stops_on_the_lane_it_changes_to() -> None:
    t = np.linspace(0.0, 8.0, 41)
    y, drifting = predict_lateral(np.array([6.75, 8.0, 4.1]), np.array([-1.0, 0.05, -0.3]), t, P)
    assert y[-1, 0] == pytest.approx(4.0)  # a lane changer ends on the centre line, not past it
    assert drifting[0, 0] and not drifting[-1, 0]
    assert y[-1, 1] == pytest.approx(8.0)  # wobbling about its own centre: no drift
    assert y[-1, 2] == pytest.approx(4.0)  # correcting onto its centre


def test_neighbours_side_by_side_are_no_obstacles() -> None:
    # slow traffic and a stopped queue right beside the ego in both neighbouring lanes
    side = [_car(x, y, v) for x in (-8.0, 0.0, 8.0, 20.0) for y, v in ((0.0, 6.0), (8.0, 0.0))]
    r = plan(EGO, Decision(4.0, 25.0), _join(*side))
    assert not r.emergency
    assert r.s_d.min() > 24.0  # keeps its speed: nothing is ahead in its lane


def test_slow_car_cutting_in_far_ahead_is_followed_not_an_emergency() -> None:
    # 100 m ahead at 10 m/s, halfway into the ego's lane (the cut-in scenario's ramp cars)
    r = plan(EGO, Decision(4.0, 25.0), _car(100.0, 6.75, 10.0, vy=-1.5))
    assert not r.emergency
    assert r.s_d[-1] < 12.0  # slows to its speed
    _assert_within_limits(r)


def test_keeps_a_time_gap_to_a_slower_car_ahead() -> None:
    lead = _car(40.0, 4.0, 20.0)
    r = plan(FrenetState(0.0, 20.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 25.0), lead)
    gap_end = 40.0 + 20.0 * P.t_max - P.ego_length - r.s[-1]  # bumper gap at the end
    assert gap_end > P.obstacle_gap + 0.8 * P.obstacle_time_gap * 20.0  # no tailgating


def test_accelerates_from_standstill_on_an_empty_road() -> None:
    r = plan(FrenetState(0.0, 0.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 25.0), Surroundings.empty())
    assert not r.emergency and r.s_d[-1] > 10.0
    _assert_within_limits(r)


def test_faster_car_merging_in_behind_is_not_an_obstacle() -> None:
    # 40 m behind in the left lane at 35 m/s, moving into the ego's lane: its job to keep clear
    others = _car(-40.0, 1.0, 35.0, vy=1.0)
    r = plan(EGO, Decision(4.0, 25.0), others)
    assert not r.emergency and r.s_d.min() > 24.0
    # but the ego does not change lanes in front of it into its lane
    r = plan(EGO, Decision(0.0, 25.0), _car(-30.0, 0.0, 35.0))
    assert not r.emergency and abs(r.d[-1] - 4.0) < 1e-6


def test_hard_braking_car_ahead_gives_a_braking_plan_not_an_emergency() -> None:
    # 35 m ahead and braking at 6 m/s^2: no polynomial brakes hard enough, a braking
    # profile does (the hard-brake scenario)
    r = plan(EGO, Decision(4.0, 25.0), _car(35.0, 4.0, 24.0, ax=-6.0))
    assert not r.emergency and r.reason == "ok (braking)"
    assert r.s_dd.min() == pytest.approx(-P.max_decel)
    _assert_within_limits(r)


def test_stopped_ego_close_behind_a_stopped_car_may_stay() -> None:
    # already closer than the standstill gap (and crawling at 1 cm/s): no emergency
    for v0, a0 in ((0.0, 0.0), (0.01, -0.02)):
        r = plan(FrenetState(0.0, v0, a0, 4.0, 0.0, 0.0), Decision(4.0, 25.0), _car(6.5, 4.0, 0.0))
        assert not r.emergency, r.reason
        assert r.s[-1] <= 0.01  # and it does not close in


def test_reference_vehicle_is_followed_at_its_gap_without_headway_cost() -> None:
    # a platoon follower 10 m behind its predecessor at 25 m/s (a 5 m bumper gap)
    pred = _car(10.0, 4.0, 25.0)
    lead = FollowTarget(s=10.0, speed=25.0, accel=0.0, gap=10.0)
    r = plan(EGO, Decision(4.0, 25.0, lead), pred)
    assert not r.emergency and r.follow_feasible
    assert r.s[-1] == pytest.approx(10.0 + 25.0 * P.t_max - 10.0, abs=0.5)


def test_stopped_car_sticking_into_the_lane_is_an_obstacle() -> None:
    # stopped half-way through a lane change from the right lane, nose 0.16 m into the
    # ego's lane: with its heading it is in the way (aligned with the road it would not be)
    stuck = _car(8.0, 6.47, 0.0)._replace(heading=np.array([-0.157]))
    ego = FrenetState(0.0, 2.0, 0.0, 4.0, 0.0, 0.0)
    r = plan(ego, Decision(4.0, 25.0), stuck)
    front_hdv = 8.0 - P.rear_overhang + 5.0 * np.cos(0.157)
    assert r.s[-1] + P.ego_length - P.rear_overhang < front_hdv  # does not drive past it
    aligned = plan(ego, Decision(4.0, 25.0), _car(8.0, 6.47, 0.0))
    assert aligned.s_d[-1] > 10.0  # (the same car aligned with the road leaves room)
