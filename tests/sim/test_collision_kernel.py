"""grdf.sim.collision_kernel: the compiled broad phase gives candidate_pairs' NumPy pairs in
the same order, on random boxes (several roads, equal positions, NaN extents, dense and
sparse traffic)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf import jit
from grdf.sim import collision_kernel as ck
from grdf.sim.collision import candidate_pairs, find_collisions


def _boxes(seed: int, n: int, groups: int, spread: float) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    cx = rng.uniform(0.0, spread, n)
    if n:
        cx[rng.random(n) < 0.15] = cx[0]  # ties
    cy = rng.choice([0.0, 4.0, 8.0], n) + rng.uniform(-2.0, 2.0, n)
    rx, ry = rng.uniform(1.0, 6.0, n), rng.uniform(0.8, 1.5, n)
    g = rng.integers(0, groups, n) if groups > 1 else None
    return cx, cy, rx, ry, g  # type: ignore[return-value]


def _numpy(*args: object) -> tuple[np.ndarray, np.ndarray]:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(jit, "JIT", False)
        return candidate_pairs(*args)  # type: ignore[arg-type]


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(0, 80), groups=st.integers(1, 3),
       spread=st.sampled_from([30.0, 300.0, 3000.0]), nan=st.booleans())  # fmt: skip
def test_compiled_broad_phase_equals_numpy(seed: int, n: int, groups: int, spread: float,
                                           nan: bool) -> None:
    assert jit.JIT
    cx, cy, rx, ry, g = _boxes(seed, n, groups, spread)
    if nan and n:
        rx[0] = np.nan  # (the reach is NaN: no pair, in both)
    got, want = candidate_pairs(cx, cy, rx, ry, g), _numpy(cx, cy, rx, ry, g)
    for a, b in zip(got, want):
        assert a.dtype == b.dtype and np.array_equal(a, b)


def test_dense_roads_give_many_pairs_and_collisions() -> None:
    cx, cy, rx, ry, g = _boxes(0, 80, 2, 60.0)
    i, j = candidate_pairs(cx, cy, rx, ry, g)
    assert i.size > 50 and np.array_equal((i, j), _numpy(cx, cy, rx, ry, g))
    x, y = cx - 2.0, cy
    heading, length, width = np.zeros(80), 2 * rx, 2 * ry - 1e-9
    hits = find_collisions(x, y, heading, length, width, np.full(80, 1.0), g)
    assert hits[0].size > 0


def test_the_plain_python_loop_equals_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("_near", "any_near", "sweep_loop"):
        fn = getattr(ck, name)
        assert hasattr(fn, "py_func")
        monkeypatch.setattr(ck, name, fn.py_func)
    cx, cy, rx, ry, g = _boxes(5, 60, 2, 100.0)
    got = candidate_pairs(cx, cy, rx, ry, g)
    assert all(np.array_equal(a, b) for a, b in zip(got, _numpy(cx, cy, rx, ry, g)))
