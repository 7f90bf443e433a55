"""Hand scenes of the lower layers (the issue's (a)-(d)), phases and the interface."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.game import GameParams, LowerDecision, make_lower_layer, phase_of
from grdf.game.scene import Car, make_scene, random_scene
from grdf.pdi import compute_pdi
from grdf.sim.config import SimConfig

CFG = SimConfig()
KINDS = ("grdf", "grdf-gt", "rrl")
SPLIT_01_2 = 1  # configuration (0)(1,2)
ONE = 0  # configuration (0,1,2)


def decide(kind: str, platoon: list[Car], others: list[Car], configuration: int,
           params: GameParams | None = None) -> LowerDecision:
    """One decision of a fresh lower layer on a hand-made scene (messages sent first)."""
    inp = make_scene(platoon, others)
    layer = make_lower_layer(kind, CFG, params)
    layer.reset(inp, np.random.default_rng(0))
    layer.observe(inp)
    return layer.decide(inp, configuration)


LINE = [Car(100.0, 1), Car(90.0, 1), Car(80.0, 1)]  # the platoon in the middle lane
# an HDV in the right lane between members 0 and 1, cutting in ahead of member 1
CUT_IN = Car(96.0, 2, 24.0, target_lane=1, vy=-1.2)


@pytest.mark.parametrize("kind", KINDS)
def test_a_cut_in_moves_the_threatened_subplatoon_left(kind: str) -> None:
    d = decide(kind, LINE, [CUT_IN], SPLIT_01_2)
    assert d.phase == "split"  # one sub-platoon on the road, two asked for
    assert d.target_lane.tolist() == [1, 0, 0]  # (1, 2) go left, 0 keeps its lane
    assert d.joint_action == (0, 1, 1)
    # 2 follows 1 (the member ahead in its target lane); 1 has nobody ahead in lane 0
    slots = make_scene(LINE, [CUT_IN]).platoon
    assert d.reference.tolist() == [-1, -1, int(slots[1])]


@pytest.mark.parametrize("kind", KINDS)
def test_a_blocked_left_lane_keeps_the_platoon(kind: str) -> None:
    beside = [Car(91.0, 0), Car(81.0, 0)]  # cars alongside members 1 and 2 in the left lane
    d = decide(kind, LINE, [CUT_IN, *beside], SPLIT_01_2)
    assert d.target_lane.tolist() == [1, 1, 1]
    if kind != "rrl":
        assert d.pruning["unsafe_gap"] >= 4  # left for 1 and 2, right for 0, 1 (and 2)


SPLIT = [Car(100.0, 1), Car(88.0, 0), Car(78.0, 0)]  # 1 and 2 split off into the left lane
SLOW_LEFT = Car(140.0, 0, 20.0)  # a slower car ahead of them in the left lane


@pytest.mark.parametrize("kind", KINDS)
def test_b_merge_brings_split_members_back_behind_the_leader(kind: str) -> None:
    d = decide(kind, SPLIT, [SLOW_LEFT], ONE)
    assert d.phase == "merge" and d.physical == 1  # the road shows (0)(1,2)
    assert d.target_lane.tolist() == [1, 1, 1]
    slots = make_scene(SPLIT, [SLOW_LEFT]).platoon
    assert d.reference.tolist() == [-1, int(slots[0]), int(slots[1])]


@pytest.mark.parametrize("kind", KINDS)
def test_b_no_merge_while_the_slot_behind_the_leader_is_taken(kind: str) -> None:
    d = decide(kind, SPLIT, [SLOW_LEFT, Car(84.0, 1, 25.0)], ONE)
    assert d.target_lane.tolist() == [1, 0, 0]


def layout_pdi(platoon: list[Car], others: list[Car], lanes: np.ndarray, horizon: float) -> float:
    """PDI of the layout after ``horizon`` s at constant speeds in the given lanes."""
    px = np.array([c.x + c.speed * horizon for c in platoon])
    ox = np.array([c.x + c.speed * horizon for c in others])
    oy = np.array([c.lane * 4.0 for c in others])
    return compute_pdi(px, lanes * 4.0, ox, oy, lanes_count=3).value


def test_c_grdf_gt_prefers_the_layout_with_the_lower_pdi() -> None:
    # a car has cut in between members 0 and 1 and opened a gap: the paper's example, where
    # tracking errors keep the platoon behind the intruder and the PDI takes it left
    platoon = [Car(100.0, 1), Car(55.0, 1), Car(45.0, 1)]
    intruder = [Car(85.0, 1, 25.0)]
    gt = decide("grdf-gt", platoon, intruder, ONE)
    tr = decide("grdf", platoon, intruder, ONE)
    assert gt.phase == tr.phase == "merge"
    assert tr.target_lane.tolist() == [1, 1, 1]  # J_tr: stay behind the intruder
    assert len(set(gt.target_lane.tolist())) == 1 and gt.target_lane[0] != 1  # all change
    horizon = GameParams().prediction.horizon
    pdi_gt = layout_pdi(platoon, intruder, gt.target_lane, horizon)
    pdi_tr = layout_pdi(platoon, intruder, tr.target_lane, horizon)
    assert pdi_gt < pdi_tr - 15.0  # the intruder costs about 2 k_l = 20
    # and no feasible joint action of the game has a lower PDI than GRDF-GT's choice
    lanes = 1 + np.array([0, -1, 1])[gt.joint_actions]
    assert pdi_gt <= min(layout_pdi(platoon, intruder, ln, horizon) for ln in lanes) + 1e-9


def test_d_no_joint_action_sends_two_cavs_into_the_same_gap() -> None:
    # CAV 0 in the left lane and CAV 1 in the right lane side by side, the middle lane free
    platoon = [Car(100.0, 0, 25.0), Car(99.0, 2, 25.0)]
    stopped = [Car(140.0, 0, 0.0), Car(140.0, 2, 0.0)]  # both want to leave their lanes
    d = decide("grdf", platoon, stopped, 1)  # (0)(1): each on its own
    both_in = (d.joint_actions[:, 0] == 2) & (d.joint_actions[:, 1] == 1)
    assert not both_in.any() and d.pruning["same_space"] == 1
    assert sorted(d.target_lane.tolist()).count(1) == 1  # exactly one takes the middle lane


def test_phases() -> None:
    assert phase_of(((0, 1, 2),), ((0,), (1, 2))) == "split"
    assert phase_of(((0,), (1, 2)), ((0, 1, 2),)) == "merge"
    assert phase_of(((0,), (1, 2)), ((0,), (1, 2))) == "hold"
    assert phase_of(((0, 1), (2,)), ((0,), (1, 2))) == "split"  # cut after 0 still to make
    assert phase_of(((0,), (1,), (2, 3)), ((0, 1, 2), (3,))) == "merge"


def test_decision_is_loggable_and_consistent() -> None:
    d = decide("grdf", LINE, [CUT_IN], SPLIT_01_2)
    a, n = d.profits.shape
    assert n == 3 and d.joint_actions.shape == (a, n) and d.coalition_profits.shape == (a, 2)
    assert np.allclose(d.coalition_profits, np.stack([d.profits[:, 0],
                                                      d.profits[:, 1:].sum(1)], 1))
    assert np.allclose(sum(d.terms.values()), d.profits)
    assert tuple(d.joint_actions[d.chosen]) == d.joint_action
    assert d.pruning["joint_feasible"] == a and d.pruning["joint_total"] == 27
    assert d.solver == "enumeration" and d.n_equilibria >= 1 and d.flags == ()


def test_milp_solver_gives_the_same_decision() -> None:
    p = GameParams(solver="milp")
    for platoon, others, c in ((LINE, [CUT_IN], SPLIT_01_2), (SPLIT, [SLOW_LEFT], ONE)):
        enum = decide("grdf", platoon, others, c)
        milp = decide("grdf", platoon, others, c, p)
        assert milp.solver == "milp"
        assert enum.profits[enum.chosen].sum() == pytest.approx(milp.profits[milp.chosen].sum())


def test_bad_input() -> None:
    with pytest.raises(ConfigError, match="kind"):
        make_lower_layer("game", CFG)
    with pytest.raises(ConfigError, match="params"):
        make_lower_layer("rrl", CFG, GameParams())
    with pytest.raises(ConfigError, match="solver"):
        GameParams(solver="cplex")
    with pytest.raises(ConfigError, match="idx"):
        decide("grdf", LINE, [], 4)  # 3 CAVs have configurations 0..3


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 4), n_others=st.integers(0, 20),
       cfg=st.integers(0, 7), kind=st.sampled_from(KINDS))
def test_random_roads_give_finite_profits_and_valid_decisions(seed, n, n_others, cfg,
                                                              kind) -> None:
    rng = np.random.default_rng(seed)
    inp = random_scene(rng, n, n_others, min_gap=0.0)  # cars may even sit on each other
    layer = make_lower_layer(kind, CFG)
    layer.reset(inp, np.random.default_rng(0))
    layer.observe(inp)
    d = layer.decide(inp, cfg % (1 << (n - 1)))
    assert np.isfinite(d.profits).all()
    assert ((d.target_lane >= 0) & (d.target_lane < inp.lanes_count)).all()
    members = set(inp.platoon.tolist())
    assert all(r == -1 or r in members for r in d.reference.tolist())
    assert d.phase in ("hold", "split", "merge")
    if kind != "rrl":
        assert tuple(d.joint_actions[d.chosen]) == d.joint_action


@pytest.mark.parametrize("kind", KINDS)
def test_cars_on_top_of_members_keep_the_profits_finite(kind: str) -> None:
    # a crashed car exactly at the leader's place and an HDV exactly at member 1's
    d = decide(kind, [Car(100.0, 1), Car(90.0, 1)],
               [Car(90.0, 1, 25.0), Car(100.0, 1, 0.0, crashed=True)], 0)
    assert np.isfinite(d.profits).all() and d.target_lane.shape == (2,)


@pytest.mark.parametrize("kind", KINDS)
def test_a_target_lane_off_the_road_is_not_continued(kind: str) -> None:
    # member 1 reports a target lane right of the rightmost lane (a bad message)
    d = decide(kind, [Car(100.0, 2), Car(90.0, 2, target_lane=3)], [], 0)
    assert d.target_lane.tolist() == [2, 2]


def _scene_with(field: str, slot: int, value: object) -> object:
    import dataclasses

    inp = make_scene([Car(100.0, 1), Car(90.0, 1), Car(80.0, 1)], [CUT_IN, Car(300.0, 0)])
    arr = getattr(inp, field).copy()
    arr[slot] = value
    return dataclasses.replace(inp, **{field: arr})


@pytest.mark.parametrize("kind", ["grdf", "grdf-gt", "rrl"])
@pytest.mark.parametrize("field, slot, value, named", [
    ("x", 2, np.nan, "inp.x"),  # the leader (slots: the two others, then the platoon)
    ("y", 0, np.inf, "inp.y"),  # the cutting-in HDV
    ("speed", 3, np.nan, "inp.speed"),
    ("heading", 4, -np.inf, "inp.heading"),
    ("accel", 1, np.nan, "inp.accel"),
    ("active", 3, False, "inp.platoon"),  # a member's slot not in use
])
def test_a_non_finite_or_inconsistent_input_is_refused_naming_the_field(
        kind: str, field: str, slot: int, value: object, named: str) -> None:
    good = make_scene([Car(100.0, 1), Car(90.0, 1), Car(80.0, 1)], [CUT_IN, Car(300.0, 0)])
    layer = make_lower_layer(kind, SimConfig())
    layer.reset(good, np.random.default_rng(0))
    layer.observe(good)
    bad = _scene_with(field, slot, value)
    with pytest.raises(ConfigError) as err:
        layer.decide(bad, 1)  # type: ignore[arg-type]
    assert err.value.field == named
    with pytest.raises(ConfigError):
        make_lower_layer(kind, SimConfig()).reset(bad, np.random.default_rng(0))  # type: ignore[arg-type]


def test_an_inactive_slots_leftovers_do_not_matter() -> None:
    import dataclasses

    inp = make_scene([Car(100.0, 1), Car(90.0, 1), Car(80.0, 1)], [CUT_IN, Car(300.0, 0)])
    active, x = inp.active.copy(), inp.x.copy()
    active[1], x[1] = False, np.nan  # the far HDV's slot is free, its x stale
    parked = dataclasses.replace(inp, active=active, x=x)
    without = make_scene([Car(100.0, 1), Car(90.0, 1), Car(80.0, 1)], [CUT_IN])
    got, want = (_decide_on(kind_inp) for kind_inp in (parked, without))
    np.testing.assert_array_equal(got.target_lane, want.target_lane)
    assert got.phase == want.phase and got.joint_action == want.joint_action


def _decide_on(inp: object) -> LowerDecision:
    layer = make_lower_layer("grdf", SimConfig())
    layer.reset(inp, np.random.default_rng(0))  # type: ignore[arg-type]
    layer.observe(inp)  # type: ignore[arg-type]
    return layer.decide(inp, 1)  # type: ignore[arg-type]
