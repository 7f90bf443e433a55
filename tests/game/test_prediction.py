"""The game's prediction: lateral quintics (against the planner's), others, joint following."""

from __future__ import annotations

import math

import numpy as np
import pytest
from joint_scene import every_joint_action

from grdf.errors import ConfigError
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


def _scalar_cacc(p: PredictionParams, x: list, vel: list, i: int, j: int) -> float:
    """The LQR's CACC law of CAV i behind member j."""
    return p.k_gap * (x[j] - x[i] - p.d_target) + p.k_rel * (vel[j] - vel[i])


def _scalar_step(v, others, p: PredictionParams, k: int, x: list, vel: list, y: list,
                 ref: list) -> tuple[list, list]:
    """One step for every CAV of one row: (x, v, gap, closing, front member) and acceleration."""
    n, m, half, wo = len(x), others.x.shape[1], 0.5 * v.width, v.others.width
    step, acc = [], []
    for i in range(n):
        mem = [j for j in range(n) if j != i and abs(y[i] - y[j]) < 2 * half + p.lat_margin
               and x[j] - x[i] > 0.0]
        oth = [o for o in range(m) if abs(y[i] - others.y[k, o]) < half + 0.5 * wo[o]
               + p.lat_margin and others.x[k, o] - x[i] > 0.0]
        dm = min((x[j] - x[i], j) for j in mem) if mem else (math.inf, -1)
        do = min((others.x[k, o] - x[i], o) for o in oth) if oth else (math.inf, -1)
        member_first = dm[0] <= do[0]
        v_front = vel[dm[1]] if member_first else float(others.vx[k, do[1]])
        step.append((x[i], vel[i], min(dm[0], do[0]) - v.length, vel[i] - v_front,
                     member_first and dm[0] < math.inf))
        goal = (_scalar_cacc(p, x, vel, i, ref[i]) if ref[i] >= 0
                else p.idm_accel * (1.0 - (vel[i] / p.cruise_speed) ** 4))
        cap = min([_scalar_cacc(p, x, vel, i, j) for j in mem if j != ref[i]], default=math.inf)
        inter = p.idm_accel
        if do[1] >= 0:
            vo = float(others.vx[k, do[1]])
            c_int = 1.0 / (2.0 * math.sqrt(p.idm_accel * p.idm_decel))
            s = p.idm_jam + max(vel[i] * (p.idm_time_gap + (vel[i] - vo) * c_int), 0.0)
            inter = p.idm_accel * (1.0 - (s / max(do[0] - v.length, 0.1)) ** 2)
        acc.append(min(max(min(goal, cap, inter), -p.max_decel), p.max_accel))
    return step, acc


def scalar_prediction(v, codes, lanes, lat_y, others, p: PredictionParams) -> np.ndarray:
    """The following law of the module docstring, one row, one CAV, one step at a time in
    Python floats: (A, K+1, n, 5) x, v, gap, closing and front-member flag."""
    n, rows = v.x.size, []
    for r in range(codes.shape[0]):
        x, vel = [float(a) for a in v.x], [max(float(a), 0.0) for a in v.vx]
        ref = []
        for i in range(n):  # nearest member ahead (current x) with the same target lane
            ahead = [(v.x[j] - v.x[i], j) for j in range(n) if lanes[r, j] == lanes[r, i]
                     and 0.0 < v.x[j] - v.x[i] <= p.follow_range]
            ref.append(min(ahead)[1] if ahead else -1)
        out = []
        for k in range(p.steps + 1):
            y = [lat_y[i, codes[r, i], k] for i in range(n)]
            step, acc = _scalar_step(v, others, p, k, x, vel, y, ref)
            out.append(step)
            for i in range(n):
                v_new = max(vel[i] + acc[i] * p.dt, 0.0)
                x[i], vel[i] = x[i] + 0.5 * p.dt * (vel[i] + v_new), v_new
        rows.append(out)
    return np.array(rows, dtype=np.float64)


@pytest.mark.parametrize("seed", range(24))
def test_joint_prediction_equals_a_scalar_brute_force(seed: int) -> None:
    # every joint action (pruned or not) on random roads: free (no HDV) and dense traffic
    rng = np.random.default_rng([seed, 11])
    n, n_others = 2 + seed % 3, (0, 6, 16)[seed % 3 if seed < 12 else (seed + 1) % 3]
    v, codes, lanes, lat, others, pred = every_joint_action(rng, n, n_others, P)
    want = scalar_prediction(v, codes, lanes, lat[0], others, P)
    got = np.stack([pred.x, pred.vx, pred.gap, pred.closing, pred.front_member], axis=-1)
    got = got.transpose(1, 0, 2, 3)  # (A, K+1, n, 5)
    w = want
    finite = np.isfinite(w[..., 2])
    assert np.allclose(got[..., :2], w[..., :2], rtol=1e-12, atol=1e-9)
    assert np.array_equal(np.isfinite(got[..., 2]), finite)
    assert np.allclose(got[..., 2][finite], w[..., 2][finite], rtol=1e-12, atol=1e-9)
    assert np.allclose(got[..., 3][finite], w[..., 3][finite], rtol=1e-12, atol=1e-9)
    assert np.array_equal(got[..., 4].astype(bool), w[..., 4].astype(bool))


@pytest.mark.parametrize(("field", "value"), [
    ("idm_jam", 0.0), ("idm_jam", -1.0), ("idm_time_gap", -0.1), ("horizon", 0.0),
    ("dt", 20.0), ("lat_margin", float("nan")), ("cruise_speed", 0.0), ("idm_accel", float("inf")),
])
def test_bad_prediction_params_name_their_field(field: str, value: float) -> None:
    """One ConfigError naming the field (IDM's jam distance s0 must be positive)."""
    with pytest.raises(ConfigError, match=f"^{field}="):
        PredictionParams(**{field: value})
    assert PredictionParams(idm_time_gap=0.0, lat_margin=0.0).idm_time_gap == 0.0
