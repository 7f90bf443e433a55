"""Pruning against an independent loop-by-loop check of the same rules on random scenes."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.game.actions import action_set
from grdf.game.configurations import configuration_from_index, n_configurations
from grdf.game.lower_layer import game_params_for
from grdf.game.prediction import lateral_paths, predict_joint, predict_others
from grdf.game.profits import profit_table
from grdf.game.pruning import prune
from grdf.game.scene import random_scene
from grdf.game.solvers import joint_actions, solve_enumeration
from grdf.game.view import LeaderInbox
from grdf.planning.polynomials import evaluate, quintic_coeffs
from grdf.sim.config import SimConfig

P = game_params_for(SimConfig())
W, L, WIDTH = 4.0, 5.0, 2.0


def lateral(y0: float, vy0: float, ay0: float, target: int, t: np.ndarray) -> np.ndarray:
    """The planner's quintic to the target centre (grdf.planning), held after its end."""
    pp = P.prediction
    T = float(np.clip(pp.lane_change_time * abs(target * W - y0) / W, pp.min_change_time,
                      pp.lane_change_time))
    return evaluate(quintic_coeffs(y0, vy0, ay0, target * W, 0.0, 0.0, T), t,
                    horizon=np.array([T])).p[0]


def other_at(o, t: float) -> tuple[float, float, float]:
    """(x, y, vx) of a sensed car at time t: constant speed or braking to a stop; lateral
    speed until its indicated lane's centre."""
    b = min(o["ax"], 0.0)
    tau = min(t, o["vx"] / -b) if b < 0 else t
    y_end = o["target"] * W
    y = o["y"] + o["vy"] * t
    y = min(max(y, min(o["y"], y_end)), max(o["y"], y_end))
    return o["x"] + o["vx"] * tau + 0.5 * b * tau * tau, y, o["vx"] + b * tau


def infeasible_rows(view) -> set[tuple[int, ...]]:
    """Joint actions breaking a pruning rule, by plain loops (grdf/game/pruning.py's rules)."""
    pr = P.pruning
    t = P.prediction.times
    n = view.x.size
    near = [int(np.clip(np.floor(y / W + 0.5), 0, 2)) for y in view.y]
    others = [dict(x=view.others.x[j], y=view.others.y[j], vx=view.others.vx[j],
                   vy=view.others.vy[j], ax=view.others.ax[j],
                   target=view.others.target_lane[j]) for j in range(view.others.x.size)]
    paths, bad_action, enters = {}, {}, {}
    for i in range(n):
        c, tl, y = near[i], int(view.target_lane[i]), float(view.y[i])
        if tl != c:
            allowed = {0, 1 if tl < c else 2}
        elif abs(y - c * W) > P.settle_tol:
            allowed = {0, 1 if y < c * W else 2}
        else:
            allowed = {0, 1, 2}
        for k in range(3):
            target = c + (0, -1, 1)[k]
            enters[i, k] = target != c
            if not 0 <= target <= 2 or k not in allowed:
                bad_action[i, k] = True
                continue
            paths[i, k] = lateral(y, float(view.vy[i]), float(view.states[i, 6]), target, t)
            v = max(float(view.vx[i]), 0.0)
            bad = False
            for s, tk in enumerate(t):
                if not enters[i, k] or abs(paths[i, k][s] - target * W) >= 0.5 * (W + WIDTH):
                    continue
                xi = view.x[i] + v * tk
                for o in others:
                    xo, yo, vo = other_at(o, tk)
                    if abs(yo - target * W) >= 0.5 * (W + WIDTH):
                        continue
                    if xo >= xi:
                        need = pr.jam_gap + pr.time_gap_front * v + pr.closing_horizon * max(v - vo, 0)
                        bad |= xo - xi - L < need
                    else:
                        need = pr.jam_gap + pr.time_gap_rear * vo + pr.closing_horizon * max(vo - v, 0)
                        bad |= xi - xo - L < need
            bad_action[i, k] = bad
    out = set()
    for row in itertools.product(range(3), repeat=n):
        if any(bad_action[i, row[i]] for i in range(n)):
            out.add(row)
            continue
        for i, j in itertools.combinations(range(n), 2):
            if not (enters[i, row[i]] or enters[j, row[j]]):
                continue
            for s in range(1, t.size):
                xi = view.x[i] + max(view.vx[i], 0) * t[s]
                xj = view.x[j] + max(view.vx[j], 0) * t[s]
                if (abs(xi - xj) < L + pr.margin_lon
                        and abs(paths[i, row[i]][s] - paths[j, row[j]][s]) < WIDTH + pr.margin_lat):
                    out.add(row)
    return out


def view_of(inp):
    box = LeaderInbox(P.channel, P.sensing)
    box.reset(inp, np.random.default_rng(0))
    box.send(inp)
    return box.view(inp, (tuple(range(inp.platoon.size)),))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 4), n_others=st.integers(0, 14),
       cfg=st.integers(0, 7))
def test_pruning_removes_exactly_the_infeasible_joint_actions(seed, n, n_others, cfg) -> None:
    view = view_of(random_scene(np.random.default_rng(seed), n, n_others))
    acts = action_set(view.y, view.target_lane, 3, W, P.settle_tol)
    lat = lateral_paths(view, acts.target, P.prediction)
    others = predict_others(view.others, W, P.prediction)
    pruned = prune(view, acts, lat[0], others, P.prediction, P.pruning)
    kept = {tuple(int(a) for a in r) for r in pruned.codes}
    bad = infeasible_rows(view)
    everything = {tuple(int(a) for a in r) for r in joint_actions(n)}
    assert kept == everything - bad
    assert (0,) * n in kept  # every CAV keeping its nearest lane always survives
    c = pruned.counts
    assert c["joint_feasible"] == len(kept) and c["joint_total"] == 3**n
    # the game without pruning (every joint action on the road, even unsafe ones): when
    # the action it chooses is feasible, pruning has kept it
    groups = configuration_from_index(n, cfg % n_configurations(n))
    codes = joint_actions(n)
    on_road = acts.allowed[np.arange(n)[None, :], codes].all(axis=1)
    codes = codes[on_road]
    lanes = acts.target[np.arange(n)[None, :], codes]
    new = acts.new_change[np.arange(n)[None, :], codes]
    abort = acts.abort[np.arange(n)[None, :], codes]
    pred = predict_joint(view, codes, lanes, lat, others, P.prediction)
    table = profit_table(pred, others, view, lanes, new, abort, groups, "tracking", P.profits)
    choice = tuple(int(a) for a in codes[solve_enumeration(codes, table.profits, groups,
                                                           new.sum(1)).row])
    if choice not in bad:
        assert choice in kept
