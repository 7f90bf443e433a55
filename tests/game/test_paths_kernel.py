"""grdf.game.paths_kernel: the compiled lateral paths and predictions of the sensed vehicles
give the NumPy steps' doubles, bit for bit, on random scenes (lane changes of every length,
braking and stopped cars, indicated lanes, changed prediction parameters)."""

from __future__ import annotations

import numpy as np
import pytest
from bits import same_doubles
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf import jit
from grdf.game import paths_kernel as pk
from grdf.game.actions import action_set
from grdf.game.communication import ChannelParams
from grdf.game.prediction import (
    PredictionParams,
    lateral_paths,
    lateral_paths_numpy,
    predict_others,
    predict_others_numpy,
)
from grdf.game.scene import random_scene
from grdf.game.view import GameView, LeaderInbox, Others, SensingParams


def _view(seed: int, n: int, n_others: int) -> tuple[GameView, Others]:
    """A random road read through the LLPF inbox, with some cars braking or stopped."""
    rng = np.random.default_rng(seed)
    inp = random_scene(rng, n, n_others, spread=0.5)
    box = LeaderInbox(ChannelParams(), SensingParams())
    box.reset(inp, np.random.default_rng(0))
    box.send(inp)
    v = box.view(inp, (tuple(range(n)),))
    o = v.others
    m = o.x.size
    ax = np.where(rng.random(m) < 0.4, rng.choice([-6.0, -0.0, 0.0, -1e-9], m), o.ax)
    vx = np.where(rng.random(m) < 0.2, rng.choice([0.0, -0.0, 1e-3, -2.0], m), o.vx)
    vy = np.where(rng.random(m) < 0.3, rng.choice([0.0, 0.6, -0.6], m), o.vy)
    return v, o._replace(ax=ax, vx=vx, vy=vy)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 5), n_others=st.integers(0, 30),
       change=st.sampled_from([4.0, 2.5, 6.0]), dt=st.sampled_from([0.2, 0.5]))  # fmt: skip
def test_compiled_paths_equal_numpy(seed: int, n: int, n_others: int, change: float,
                                    dt: float) -> None:
    assert jit.JIT
    p = PredictionParams(lane_change_time=change, min_change_time=1.0, dt=dt)
    v, others = _view(seed, n, n_others)
    acts = action_set(v.y, v.target_lane, 3, 4.0, 1.0)
    for a, b in zip(lateral_paths(v, acts.target, p), lateral_paths_numpy(v, acts.target, p)):
        assert same_doubles(a, b)
    got, want = predict_others(others, 4.0, p), predict_others_numpy(others, 4.0, p)
    for name, a, b in zip(want._fields, got, want):
        assert same_doubles(a, b), name


def test_the_scenes_change_lanes_and_brake_to_a_stop() -> None:
    p = PredictionParams()
    moved = stopped = 0
    for seed in range(20):
        v, others = _view(seed, 3, 20)
        acts = action_set(v.y, v.target_lane, 3, 4.0, 1.0)
        pos, _ = lateral_paths_numpy(v, acts.target, p)
        moved += int((np.abs(pos[:, :, -1] - pos[:, :, 0]) > 1.0).sum())
        pred = predict_others_numpy(others, 4.0, p)
        stopped += int(((pred.vx[-1] == 0.0) & (pred.vx[0] > 0.0)).sum())
    assert moved > 0 and stopped > 0


def test_the_plain_python_loops_equal_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("_maximum", "_minimum", "_coefficients", "lateral_loop", "others_loop"):
        fn = getattr(pk, name)
        assert hasattr(fn, "py_func")
        monkeypatch.setattr(pk, name, fn.py_func)
    p = PredictionParams()
    v, others = _view(3, 3, 12)
    acts = action_set(v.y, v.target_lane, 3, 4.0, 1.0)
    for a, b in zip(lateral_paths(v, acts.target, p), lateral_paths_numpy(v, acts.target, p)):
        assert a.tobytes() == b.tobytes()
    for a, b in zip(predict_others(others, 4.0, p), predict_others_numpy(others, 4.0, p)):
        assert a.tobytes() == b.tobytes()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 6))
def test_compiled_lateral_paths_from_anywhere_across_the_road(seed: int, n: int) -> None:
    """Members anywhere across the lanes with any lateral speed and acceleration: every
    change length (so horizons T of every value) gives NumPy's doubles."""
    from types import SimpleNamespace

    from grdf.game.view import F_AY, F_VY, F_Y

    rng = np.random.default_rng(seed)
    states = rng.normal(0.0, 1.0, (n, 7))
    states[:, F_Y] = rng.uniform(-2.0, 10.0, n)
    states[:, F_VY], states[:, F_AY] = rng.normal(0.0, 0.8, n), rng.normal(0.0, 0.5, n)
    view = SimpleNamespace(states=states, lane_width=4.0)
    target = rng.integers(0, 3, (n, 3))
    p = PredictionParams()
    got = lateral_paths(view, target, p)  # type: ignore[arg-type]
    want = lateral_paths_numpy(view, target, p)  # type: ignore[arg-type]
    for a, b in zip(got, want):
        assert a.tobytes() == b.tobytes()
