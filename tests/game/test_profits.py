"""Profit terms against hand computations: J_it (Eq. 25), J_tr (Eq. 26), J_s, J_e."""

from __future__ import annotations

import math

import numpy as np
import pytest
from joint_scene import every_joint_action

from grdf.game.prediction import JointPrediction
from grdf.game.profits import ProfitParams, efficiency, integrity, tracking

P = ProfitParams()


def test_integrity_is_minus_the_lane_entropy_and_highest_in_one_lane() -> None:
    lanes = np.array([[1, 1, 1], [1, 1, 0], [0, 1, 2], [1, 0, 0]])
    j = integrity(lanes, ((0, 1, 2),), lanes_count=3)
    h2 = -(2 / 3 * math.log(2 / 3) + 1 / 3 * math.log(1 / 3))
    expected = np.array([0.0, -h2, -math.log(3), -h2])
    assert np.allclose(j, expected[:, None] * np.ones((1, 3)))
    assert j[0, 0] == j.max()  # one lane is the highest
    # two coalitions: (0) alone is always whole; (1, 2) split over two lanes loses ln 2 each
    j2 = integrity(np.array([[0, 1, 2]]), ((0,), (1, 2)), lanes_count=3)
    assert np.allclose(j2, [[0.0, -math.log(2), -math.log(2)]])


def prediction(x: np.ndarray, y: np.ndarray, v: np.ndarray) -> JointPrediction:
    """A one-row, one-step prediction with the given end states (K+1 = 2 steps)."""
    arr = lambda a: np.stack([a, a])[:, None, :]  # noqa: E731
    z = np.zeros_like(arr(x))
    return JointPrediction(arr(x), arr(y), arr(v), z, z, z, z.astype(bool),
                           np.full((1, x.size), -1))


def test_tracking_is_zero_in_perfect_formation_and_sums_the_errors() -> None:
    perfect = prediction(np.array([100.0, 90.0, 80.0]), np.full(3, 4.0), np.full(3, 25.0))
    assert np.all(tracking(perfect, ((0, 1, 2),), P) == 0.0)
    # member 2: 14 m behind (4 m error), 2 m to the side, 3 m/s slower
    off = prediction(np.array([100.0, 90.0, 76.0]), np.array([4.0, 4.0, 6.0]),
                     np.array([25.0, 25.0, 22.0]))
    j = tracking(off, ((0, 1, 2),), P)
    assert j[0].tolist() == [0.0, 0.0, pytest.approx(-(4 / 10 + 2 / 4 + 3 / 5))]
    # in its own coalition member 2 has no predecessor: no error
    assert np.all(tracking(off, ((0, 1), (2,)), P) == 0.0)


def test_efficiency_is_the_mean_predicted_speed_over_the_scale() -> None:
    pred = prediction(np.zeros(2), np.zeros(2), np.array([20.0, 30.0]))
    assert efficiency(pred, P).tolist() == [[20.0 / 25.0, 30.0 / 25.0]]


@pytest.mark.parametrize("seed", range(8))
def test_risk_part_is_grdf_risks_field_at_each_body_centre(seed: int) -> None:
    # the game's vectorised risk (K, A, n) against grdf.risk.field.field_at called point by
    # point: the strongest field (Eq. 12) from every other vehicle and every other member at
    # the CAV's body centre, over the normaliser, capped at 1
    from grdf.game.prediction import PredictionParams
    from grdf.game.profits import _risk
    from grdf.risk.field import field_at, field_normaliser

    rng = np.random.default_rng([seed, 5])
    n = 2 + seed % 3
    pp = PredictionParams()
    v, codes, _, _, oth, pred = every_joint_action(rng, n, (0, 8, 16)[seed % 3], pp)
    got = _risk(pred, oth, v, P.risk)
    off_c, off_o = 0.5 * v.length - v.rear_overhang, 0.5 * v.others.length - v.rear_overhang
    norm = field_normaliser(P.risk)
    for k in range(1, pp.steps + 1):
        for r in range(codes.shape[0]):
            for i in range(n):
                rest = [j for j in range(n) if j != i]
                pos = np.concatenate([np.stack([oth.x[k], oth.y[k]], 1),
                                      np.stack([pred.x[k, r, rest], pred.y[k, r, rest]], 1)])
                vel = np.concatenate([np.stack([oth.vx[k], oth.vy[k]], 1),
                                      np.stack([pred.vx[k, r, rest], pred.vy[k, r, rest]], 1)])
                offs = np.concatenate([off_o, np.full(len(rest), off_c)])
                point = [[pred.x[k, r, i] + off_c, pred.y[k, r, i]]]
                e = field_at(point, pos, vel, [pred.vx[k, r, i], pred.vy[k, r, i]], P.risk,
                             reduce="max", obj_centre_offset=offs)[0]
                assert got[k - 1, r, i] == pytest.approx(min(e / norm, 1.0), rel=1e-9, abs=1e-11)
