"""grdf.game.pruning_kernel: the compiled gap and same-space rules give the NumPy rules'
tables on random scenes (dense traffic, so that both rules fire)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf import jit
from grdf.game.actions import action_set
from grdf.game.lower_layer import game_params_for
from grdf.game.prediction import lateral_paths, predict_others
from grdf.game.pruning import same_space, same_space_numpy, unsafe_gaps, unsafe_gaps_numpy
from grdf.game.scene import random_scene
from grdf.game.view import LeaderInbox
from grdf.sim.config import SimConfig

P = game_params_for(SimConfig())
WIDE = dataclasses.replace(P.pruning, margin_lon=12.0, margin_lat=1.5, time_gap_front=1.5)


def _inputs(seed: int, n: int, n_others: int) -> tuple:
    inp = random_scene(np.random.default_rng(seed), n, n_others)
    box = LeaderInbox(P.channel, P.sensing)
    box.reset(inp, np.random.default_rng(0))
    box.send(inp)
    view = box.view(inp, (tuple(range(n)),))
    acts = action_set(view.y, view.target_lane, 3, view.lane_width, P.settle_tol)
    lat = lateral_paths(view, acts.target, P.prediction)
    return view, acts, lat[0], predict_others(view.others, view.lane_width, P.prediction)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 5), n_others=st.integers(0, 30),
       margin_lon=st.floats(0.0, 20.0), margin_lat=st.floats(0.0, 2.0),
       time_gap=st.floats(0.0, 3.0))  # fmt: skip
def test_compiled_rules_equal_the_numpy_rules(seed: int, n: int, n_others: int,
                                              margin_lon: float, margin_lat: float,
                                              time_gap: float) -> None:
    """Margins and time gaps drawn over their ranges put the comparisons' edges anywhere."""
    assert jit.JIT  # numba is a dependency: these are compiled loops against NumPy
    view, acts, lat_y, others = _inputs(seed, n, n_others)
    params = dataclasses.replace(P.pruning, margin_lon=margin_lon, margin_lat=margin_lat,
                                 time_gap_front=time_gap, time_gap_rear=time_gap / 2)
    gaps = unsafe_gaps(view, acts, lat_y, others, P.prediction, params)
    want = unsafe_gaps_numpy(view, acts, lat_y, others, P.prediction, params)
    assert gaps.dtype == want.dtype and np.array_equal(gaps, want)
    space = same_space(view, acts, lat_y, P.prediction, params)
    assert np.array_equal(space, same_space_numpy(view, acts, lat_y, P.prediction, params))


def test_the_rules_fire_on_these_scenes() -> None:
    """The comparison above sees both values of both tables (else it could not fail)."""
    gap_hits = space_hits = 0
    for seed in range(30):
        view, acts, lat_y, others = _inputs(seed, 4, 25)
        gap_hits += int(unsafe_gaps(view, acts, lat_y, others, P.prediction, WIDE).sum())
        space_hits += int(same_space(view, acts, lat_y, P.prediction, WIDE).sum())
    assert gap_hits > 0 and space_hits > 0


def test_without_numba_the_numpy_rules_run(monkeypatch: pytest.MonkeyPatch) -> None:
    view, acts, lat_y, others = _inputs(1, 3, 20)
    want = unsafe_gaps(view, acts, lat_y, others, P.prediction, WIDE)
    monkeypatch.setattr(jit, "JIT", False)
    assert np.array_equal(unsafe_gaps(view, acts, lat_y, others, P.prediction, WIDE), want)
