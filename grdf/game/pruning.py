"""The paper's pruning strategy: drop infeasible or unsafe actions before the game is solved.

Per CAV and action (counted per pruned action):

* ``off_road``: the target lane is outside the main road;
* ``mid_change``: the third action of a CAV in mid lane change (only continue / abort stay);
* ``unsafe_gap``: a lane change whose gap in the target lane the predicted traffic makes
  unsafe.  Along the CAV's predicted lane change (its lateral quintic; longitudinally at its
  current speed), at every prediction step at which any part of its body is over the target
  lane, every other (non-platoon) vehicle with a body part in that lane must leave the bumper
  gaps of the baselines' gap rule (grdf/baselines/trigger.py ``GapParams``): ahead,
  jam + T_f v + h (v - v_front)^+; behind, jam + T_r v_rear + h (v_rear - v)^+.

Per joint action (counted per pruned joint action):

* ``same_space``: two CAVs aim at the same space: at some step t >= dt their predicted bodies
  (lateral quintics, current speeds) come closer than a body length + ``margin_lon`` along
  and a body width + ``margin_lat`` across the road, and at least one of them is entering
  another lane.  Two CAVs keeping their lanes never conflict, so the joint action "every CAV
  targets its nearest lane" always survives and the game is never empty.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from grdf.errors import check_range
from grdf.game.actions import ActionSet
from grdf.game.prediction import OthersPrediction, PredictionParams
from grdf.game.solvers import joint_actions
from grdf.game.view import GameView

__all__ = ["Pruning", "PruningParams", "prune", "same_space", "same_space_numpy", "unsafe_gaps",
           "unsafe_gaps_numpy"]


@dataclass(frozen=True)
class PruningParams:
    """Gap rule and same-space margins of the pruning."""

    # the baselines' gap rule (GapParams), so every method judges a gap alike
    jam_gap: float = 3.0  # [m] bumper gap at standstill, ahead and behind
    time_gap_front: float = 0.6  # [s] times own speed, to the new leader
    time_gap_rear: float = 0.6  # [s] times the new follower's speed
    closing_horizon: float = 1.5  # [s] times the closing speed, on either side
    # same space: closer than a body plus these (the planner's collision margins are 1 m and
    # 0.3 m; twice the longitudinal one leaves the execution layer room to adjust)
    margin_lon: float = 2.0  # [m]
    margin_lat: float = 0.3  # [m]

    def __post_init__(self) -> None:
        check_range("jam_gap", self.jam_gap, 0.0, 50.0)
        check_range("time_gap_front", self.time_gap_front, 0.0, 5.0)
        check_range("time_gap_rear", self.time_gap_rear, 0.0, 5.0)
        check_range("closing_horizon", self.closing_horizon, 0.0, 10.0)
        check_range("margin_lon", self.margin_lon, 0.0, 20.0)
        check_range("margin_lat", self.margin_lat, 0.0, 2.0)


class Pruning(NamedTuple):
    """The feasible joint actions and what the pruning removed."""

    codes: NDArray[np.int8]  # (A, n) feasible joint actions, in joint-index order
    vehicle_ok: NDArray[np.bool_]  # (n, 3) actions left per CAV
    counts: dict[str, int]  # pruned actions per rule (see module docstring) and in total


def unsafe_gaps(
    view: GameView,
    acts: ActionSet,
    lat_y: NDArray[np.float64],
    others: OthersPrediction,
    pred: PredictionParams,
    params: PruningParams,
) -> NDArray[np.bool_]:
    """(n, 3) lane changes into a gap the predicted traffic makes unsafe (module docstring):
    :func:`unsafe_gaps_numpy` compiled (:mod:`grdf.game.pruning_kernel`, the same table)
    when numba is installed."""
    from grdf import jit

    if not jit.JIT:
        return unsafe_gaps_numpy(view, acts, lat_y, others, pred, params)
    from grdf.game.pruning_kernel import unsafe_gap_loop

    c = np.array([view.lane_width, view.width, view.length, params.jam_gap,
                  params.time_gap_front, params.time_gap_rear, params.closing_horizon],
                 dtype=np.float64)  # fmt: skip
    return unsafe_gap_loop(  # type: ignore[no-any-return]
        np.ascontiguousarray(lat_y, dtype=np.float64), acts.target * view.lane_width,
        np.ascontiguousarray(acts.enters), np.asarray(view.x, dtype=np.float64),
        np.maximum(view.vx, 0.0), pred.times, np.ascontiguousarray(others.x),
        np.ascontiguousarray(others.y), np.ascontiguousarray(others.vx),
        np.asarray(view.others.width, dtype=np.float64),
        np.asarray(view.others.length, dtype=np.float64), c)


def unsafe_gaps_numpy(
    view: GameView,
    acts: ActionSet,
    lat_y: NDArray[np.float64],
    others: OthersPrediction,
    pred: PredictionParams,
    params: PruningParams,
) -> NDArray[np.bool_]:
    """:func:`unsafe_gaps` in NumPy steps on whole arrays (the compiled loop's reference)."""
    n = acts.target.shape[0]
    if others.x.shape[1] == 0:
        return np.zeros((n, 3), dtype=bool)
    w = view.lane_width
    t = pred.times
    centre = (acts.target * w)[:, :, None]  # (n, 3, 1) [m] (int64 x float: float64)
    ego_in = np.abs(lat_y - centre) < 0.5 * (w + view.width)  # (n, 3, K+1)
    o_w = view.others.width[None, None, :, None]
    o_in = np.abs(others.y.T[None, None] - centre[..., None]) < 0.5 * (w + o_w)  # (n,3,M,K+1)
    v = np.maximum(view.vx, 0.0)[:, None, None, None]
    x_ego = view.x[:, None, None, None] + v * t  # (n, 1, 1, K+1) at its current speed
    x_o, v_o = others.x.T[None, None], others.vx.T[None, None]  # (1, 1, M, K+1)
    dx = x_o - x_ego
    ahead = dx >= 0.0
    need_f = params.jam_gap + params.time_gap_front * v + params.closing_horizon * np.maximum(v - v_o, 0.0)
    need_r = (params.jam_gap + params.time_gap_rear * v_o
              + params.closing_horizon * np.maximum(v_o - v, 0.0))  # fmt: skip
    short = np.where(ahead, dx - view.length < need_f,
                     -dx - view.others.length[None, None, :, None] < need_r)  # fmt: skip
    bad = np.logical_or.reduce(ego_in[:, :, None, :] & o_in & short, axis=(2, 3))
    return bad & acts.enters


def same_space(
    view: GameView, acts: ActionSet, lat_y: NDArray[np.float64], pred: PredictionParams,
    params: PruningParams,
) -> NDArray[np.bool_]:
    """(n, 3, n, 3): CAV i playing k_i and CAV j playing k_j aim at the same space;
    :func:`same_space_numpy` compiled (the same table) when numba is installed."""
    from grdf import jit

    if not jit.JIT:
        return same_space_numpy(view, acts, lat_y, pred, params)
    from grdf.game.pruning_kernel import same_space_loop

    return same_space_loop(  # type: ignore[no-any-return]
        np.ascontiguousarray(lat_y, dtype=np.float64), np.ascontiguousarray(acts.enters),
        np.asarray(view.x, dtype=np.float64), np.maximum(view.vx, 0.0), pred.times,
        view.length + params.margin_lon, view.width + params.margin_lat)


def same_space_numpy(
    view: GameView, acts: ActionSet, lat_y: NDArray[np.float64], pred: PredictionParams,
    params: PruningParams,
) -> NDArray[np.bool_]:
    """:func:`same_space` in NumPy steps on whole arrays (the compiled loop's reference)."""
    t = pred.times[1:]
    x = view.x[:, None] + np.maximum(view.vx, 0.0)[:, None] * t[None, :]  # (n, K)
    close_x = np.abs(x[:, None, :] - x[None, :, :]) < view.length + params.margin_lon  # (n,n,K)
    y = lat_y[:, :, 1:]  # (n, 3, K)
    close_y = np.abs(y[:, :, None, None, :] - y[None, None, :, :, :]) < view.width + params.margin_lat
    meet = np.logical_or.reduce(close_y & close_x[:, None, :, None, :], axis=4)  # (n, 3, n, 3)
    moving = acts.enters[:, :, None, None] | acts.enters[None, None, :, :]
    return meet & moving & _distinct(x.shape[0])


@lru_cache(maxsize=16)
def _distinct(n: int) -> NDArray[np.bool_]:
    """(n, 1, n, 1) read-only: False where a CAV would meet itself."""
    out = ~np.eye(n, dtype=bool)[:, None, :, None]
    out.setflags(write=False)
    return out


@lru_cache(maxsize=1024)
def _candidates(n: int, ok: bytes) -> tuple[NDArray[np.int8], NDArray[np.int64], int]:
    """Joint actions whose every action is allowed by the per-vehicle rules (``ok``: the bytes
    of the (n, 3) bool table), in joint-index order; the flat index into the (n, 3, n, 3)
    same-space table of every pair i < j of every one of them (A, pairs); and how many
    joint actions the per-vehicle rules removed.  Read-only, cached per table."""
    allowed = np.frombuffer(ok, dtype=bool).reshape(n, 3)
    codes = joint_actions(n)
    members = np.arange(n)[None, :]
    cand = codes[np.logical_and.reduce(allowed[members, codes], axis=1)]
    i, j = np.triu_indices(n, 1)
    pair = (3 * i + cand[:, i]) * (3 * n) + 3 * j + cand[:, j]
    cand.setflags(write=False)
    pair.setflags(write=False)
    return cand, pair.astype(np.int64), int(codes.shape[0] - cand.shape[0])


def prune(
    view: GameView,
    acts: ActionSet,
    lat_y: NDArray[np.float64],
    others: OthersPrediction,
    pred: PredictionParams,
    params: PruningParams,
) -> Pruning:
    """Apply every pruning rule; the feasible joint actions and the counts per rule."""
    n = acts.target.shape[0]
    off, mid = acts.off_road, acts.mid_change & ~acts.off_road
    gap = unsafe_gaps(view, acts, lat_y, others, pred, params) & ~(off | mid)
    ok = ~(off | mid | gap)
    cand, pair, by_vehicle = _candidates(n, ok.tobytes())
    conflict = same_space(view, acts, lat_y, pred, params)
    clash = np.logical_or.reduce(conflict.reshape(-1).take(pair), axis=1)
    n_clash = int(np.count_nonzero(clash))
    counts = {
        "off_road": int(np.count_nonzero(off)),
        "mid_change": int(np.count_nonzero(mid)),
        "unsafe_gap": int(np.count_nonzero(gap)),
        "joint_by_vehicle_rules": by_vehicle,
        "same_space": n_clash,
        "joint_total": 3**n,
        "joint_feasible": int(cand.shape[0] - n_clash),
    }
    return Pruning(cand[~clash], ok, counts)
