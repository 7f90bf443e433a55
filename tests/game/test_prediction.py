"""The game's prediction: lateral quintics (against the planner's), others, joint following."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.game.actions import action_set
from grdf.game.communication import ChannelParams
from grdf.game.prediction import PredictionParams, lateral_paths, predict_joint, predict_others
from grdf.game.scene import Car, make_scene
from grdf.game.solvers import joint_actions
from grdf.game.view import LeaderInbox, SensingParams
from grdf.planning.polynomials import evaluate, quintic_coeffs

P = PredictionParams()


def view_of(platoon: list[Car], others: list[Car]):
    inp = make_scene(platoon, others)
    box = LeaderInbox(ChannelParams(), SensingParams())
    box.reset(inp, np.random.default_rng(0))
    box.send(inp)
    return box.view(inp, (tuple(range(len(platoon))),))


def test_lateral_paths_are_the_planners_quintics() -> None:
    # a CAV mid lane change (y = 5 m, moving left at 1 m/s) and one at its lane centre
    v = view_of([Car(100.0, 1.25, 25.0, target_lane=1, vy=-1.0), Car(90.0, 1)], [])
    acts = action_set(v.y, v.target_lane, 3, 4.0, 1.0)
    y, vy = lateral_paths(v, acts.target, P)
    t = P.times
    for i in range(2):
        for k in range(3):
            d1 = acts.target[i, k] * 4.0
            T = np.clip(P.lane_change_time * abs(d1 - v.y[i]) / 4.0, P.min_change_time,
                        P.lane_change_time)
            c = quintic_coeffs(v.y[i], v.vy[i], 0.0, d1, 0.0, 0.0, T)
            ev = evaluate(c, t, horizon=np.array([T]))
            assert np.allclose(y[i, k], ev.p[0], atol=1e-9)
            assert np.allclose(vy[i, k], ev.v[0], atol=1e-9)
    s = t[-2] / P.lane_change_time  # the step before the horizon's end, of a 4 s change
    assert y[1, 1, -2] == pytest.approx(4.0 - 4.0 * (10 * s**3 - 15 * s**4 + 6 * s**5))
    assert y[1, 1, -1] == pytest.approx(0.0)  # the 4 s change is complete at the horizon


def test_others_keep_speed_or_brake_to_a_stop_and_stop_at_their_target_lane() -> None:
    v = view_of([Car(100.0, 1)], [Car(150.0, 1, 20.0, accel=-5.0),
                                  Car(60.0, 2, 30.0, target_lane=1, vy=-2.0)])
    o = predict_others(v.others, 4.0, P)
    t = P.times
    stop = np.minimum(t, 4.0)  # 20 m/s at 5 m/s^2 stops after 4 s (beyond the 3 s horizon)
    assert np.allclose(o.x[:, 0], 150.0 + 20.0 * stop - 2.5 * stop**2)
    assert np.allclose(o.x[:, 1], 60.0 + 30.0 * t)
    assert np.allclose(o.y[:, 1], np.maximum(8.0 - 2.0 * t, 4.0))  # 2 s to the lane centre


def test_follower_closes_up_on_its_reference_and_brakes_for_an_intruder() -> None:
    # member 1 is 30 m behind member 0 in the same lane: the CACC law pulls it in
    v = view_of([Car(100.0, 1), Car(70.0, 1)], [])
    codes = joint_actions(2)[:1]
    lanes = np.array([[1, 1]])
    acts = action_set(v.y, v.target_lane, 3, 4.0, 1.0)
    lat = lateral_paths(v, acts.target, P)
    pred = predict_joint(v, codes, lanes, lat, predict_others(v.others, 4.0, P), P)
    assert pred.reference.tolist() == [[-1, 0]]
    spacing = pred.x[:, 0, 0] - pred.x[:, 0, 1]
    assert np.all(np.diff(spacing) < 0.0) and spacing[-1] > P.d_target  # closes in, no overshoot
    # first step: a = k_gap (30 - 10) = 20, clipped to max_accel
    assert pred.vx[1, 0, 1] == pytest.approx(25.0 + P.max_accel * P.dt)
    # the same follower with an HDV 8 m (bumper 3 m) ahead of it brakes instead
    v2 = view_of([Car(100.0, 1), Car(70.0, 1)], [Car(78.0, 1, 25.0)])
    o2 = predict_others(v2.others, 4.0, P)
    pred2 = predict_joint(v2, codes, lanes, lat, o2, P)
    assert pred2.vx[1, 0, 1] < 25.0
    assert pred2.gap[0, 0, 1] == pytest.approx(3.0) and not pred2.front_member[0, 0, 1]
