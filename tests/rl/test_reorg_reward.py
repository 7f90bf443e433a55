"""The reorganisation reward Rr (Eq. 15-17) on scripted states, against hand computations."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.rl.reorg_reward import (
    ReorgRewardParams,
    ReorgTracker,
    incentive,
    leader_ttc,
    reorg_terms,
)
from grdf.sim.scenarios import scenario_config
from grdf.sim.scene import Scene, SceneVehicle
from grdf.sim.simulator import Simulator

P = ReorgRewardParams()


def test_r_rf_counts_the_steps_that_split_a_single_platoon() -> None:
    # configurations asked in 8 decision steps: 0 -> 2 splits, 2 -> 3 is no new split,
    # back to 0, then 0 -> 1 splits again: 2 triggers (Eq. 16's N_trigger), N_step = 8
    tr = ReorgTracker()
    asked = [0, 2, 3, 0, 0, 1, 1, 0]
    triggered = [tr.ask(c, time=0.4 * k) for k, c in enumerate(asked)]
    assert triggered == [False, True, False, False, False, True, False, False]
    assert tr.n_triggers == 2
    assert tr.frequency() == pytest.approx(2 / 8)
    rr = [reorg_terms(triggered=t, split=c != 0, elapsed=0.0, tau0=math.inf,
                      mean_speed=P.speed_neutral, params=P).frequency
          for t, c in zip(triggered, asked)]
    assert sum(rr) == -2.0  # summed over the episode: -N_trigger


def test_r_re_grows_during_a_reorganisation_and_stops_when_reformed() -> None:
    tr = ReorgTracker()
    tr.ask(1, time=2.0)  # trigger at 2 s
    r = [reorg_terms(triggered=False, split=True, elapsed=tr.elapsed(t), tau0=10.0,
                     mean_speed=20.0, params=P).time for t in (2.0, 5.0, 8.0, 17.0)]
    assert r == pytest.approx([0.0, -3 / 15, -6 / 15, -1.0])  # -t_r / 15 s
    tr.settle(road_single=True, time=9.0)  # still split asked: keeps running
    assert tr.elapsed(10.0) == pytest.approx(8.0)
    tr.ask(0, time=10.0)
    tr.settle(road_single=False, time=10.4)  # asked back, road not re-formed yet
    assert tr.elapsed(11.0) == pytest.approx(9.0)
    tr.settle(road_single=True, time=12.0)  # re-formed: completed after 10 s
    assert tr.durations == [pytest.approx(10.0)]
    assert tr.elapsed(13.0) == 0.0


def test_r_ri_rises_as_tau0_falls_to_tau_min_and_is_paid_only_for_splits() -> None:
    # hand values with k_t = 1, tau_min = 2.5, tau_neutral = 5, speed at its neutral value:
    # tau0 = 2.5 -> 1 - 0.5 = 0.5; 5 -> 0; 10 -> 0.25 - 0.5 = -0.25; inf -> -0.5; below
    # tau_min it stays at its tau_min value
    v = P.speed_neutral
    got = [incentive(True, tau, v, P) for tau in (1.0, 2.5, 5.0, 10.0, math.inf)]
    assert got == pytest.approx([0.5, 0.5, 0.0, -0.25, -0.5])
    assert incentive(False, 1.0, v, P) == 0.0
    # efficiency part: 10 m/s below the neutral speed adds k_v * 10 / 40
    assert incentive(True, 5.0, v - 10.0, P) == pytest.approx(0.5 * 10 / 40)


@settings(max_examples=60, deadline=None)
@given(st.floats(2.5, 100.0), st.floats(2.5, 100.0))
def test_r_ri_is_monotone_in_tau0(a: float, b: float) -> None:
    lo, hi = min(a, b), max(a, b)
    assert incentive(True, lo, 20.0, P) >= incentive(True, hi, 20.0, P)


def test_weights_combine_as_eq_15() -> None:
    t = reorg_terms(triggered=True, split=True, elapsed=7.5, tau0=2.5, mean_speed=20.0,
                    params=P)
    assert t.total == pytest.approx(0.3 * -1 + 0.1 * -0.5 + 0.5 * 0.5)


def test_bad_weights_name_the_field() -> None:
    with pytest.raises(ConfigError, match="tau_neutral"):
        ReorgRewardParams(tau_neutral=1.0)
    with pytest.raises(ConfigError, match="w_time"):
        ReorgRewardParams(w_time=-1.0)


def test_leader_ttc_is_gap_over_closing_speed() -> None:
    # a car 30 m ahead of the leader's rear axle in its lane at 15 m/s: bumper gap
    # 30 - 5 = 25 m, closing v_leader - 15 -> TTC 25 / (v_leader - 15); a slower car in
    # another lane is not the leader's front vehicle
    cfg = scenario_config("free")
    sim = Simulator(cfg)
    sim.reset(0, scene=Scene(vehicles=()))
    inp = sim.control_input()
    lead = int(inp.platoon[0])
    x0, lane, v0 = float(inp.x[lead]), int(inp.lane[lead]), float(inp.speed[lead])
    other = 0 if lane > 0 else lane + 1
    scene = Scene(vehicles=(SceneVehicle(x=x0 + 30.0, lane=lane, speed=15.0),
                            SceneVehicle(x=x0 + 12.0, lane=other, speed=1.0)))
    sim.reset(0, scene=scene)
    inp = sim.control_input()
    assert v0 > 15.0
    assert leader_ttc(inp) == pytest.approx(25.0 / (v0 - 15.0), rel=1e-9)


def test_rd_counts_only_pairs_inside_the_asked_sub_platoons() -> None:
    # members at x = 200, 190, 176 (gaps 10 and 14 m between rear axles), the last one a
    # lane (4 m) to the side: all pairs -> spacing |0| and |4| m, lateral 0 and 4 m; asked
    # (0)(1,2) -> only the pair (1, 2); asked (0,1)(2) -> only (0, 1), a perfect pair
    import dataclasses

    import numpy as np

    from grdf.rl.reward import formation_errors

    sim = Simulator(scenario_config("free"))
    sim.reset(0, scene=Scene(vehicles=()))
    inp = sim.control_input()
    pl = np.asarray(inp.platoon)
    x, y, v = inp.x.copy(), inp.y.copy(), inp.speed.copy()
    x[pl], v[pl] = [200.0, 190.0, 176.0], 25.0
    y[pl] = [y[pl[0]], y[pl[0]], y[pl[0]] + 4.0]
    inp = dataclasses.replace(inp, x=x, y=y, speed=v)
    assert formation_errors(inp, 10.0) == pytest.approx((2.0, 2.0, 0.0))
    assert formation_errors(inp, 10.0, ((0,), (1, 2))) == pytest.approx((4.0, 4.0, 0.0))
    assert formation_errors(inp, 10.0, ((0, 1), (2,))) == pytest.approx((0.0, 0.0, 0.0))
    assert formation_errors(inp, 10.0, ((0,), (1,), (2,))) == (0.0, 0.0, 0.0)
