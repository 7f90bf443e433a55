"""grdf.sim.interface.non_members against NumPy's isin, on random snapshots."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.sim.batch import SimulatorBatch
from grdf.sim.interface import non_members
from grdf.sim.scenarios import scenario_config

INPUT = SimulatorBatch(scenario_config("cut-in"), 1).reset([0])[0]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(["int", "float", "odd"]))
def test_non_members_equal_isin(seed: int, kind: str) -> None:
    rng = np.random.default_rng(seed)
    n = INPUT.active.size
    active = rng.random(n) < 0.7
    pl = np.concatenate([rng.integers(0, n, rng.integers(0, 5)), rng.integers(n, n + 3, 1),
                         rng.integers(-n, 0, 2)])  # repeated and out of range ones too
    rng.shuffle(pl)
    if kind == "float":
        pl = pl.astype(float)
    elif kind == "odd":
        pl = np.append(pl.astype(float), 2.5)
    inp = dataclasses.replace(INPUT, active=active, platoon=pl)
    want = np.flatnonzero(active)
    want = want[~np.isin(want, pl)]
    got = non_members(inp)
    assert got.dtype == want.dtype and np.array_equal(got, want)


def test_the_platoon_is_left_out() -> None:
    got = non_members(INPUT)
    assert not np.isin(INPUT.platoon, got).any() and got.size == INPUT.active.sum() - 3
