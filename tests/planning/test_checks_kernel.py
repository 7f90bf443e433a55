"""grdf.planning.checks_kernel: every batched collision check the planner makes on random
requests gives, compiled, the NumPy steps' flags, risks and headway costs bit for bit."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from bits import same_doubles
from hypothesis import given, settings
from hypothesis import strategies as st
from test_plan_batch import PARAMS, _request

import grdf.planning.checks as checks
from grdf import jit
from grdf.planning import plan_batch


def _compare_calls(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Wrap the batched check so that each call is also made in NumPy steps and compared;
    the returned list grows by the number of collisions flagged at each call."""
    compiled, flagged = checks._terms_flat, []

    def both(items: list[Any], p: Any, stacked: Any = None) -> Any:
        got = compiled(items, p, stacked)
        want = checks._terms_flat_numpy(items, p, stacked)
        assert len(got) == len(want)
        for g, w in zip(got, want):
            assert all(same_doubles(a, b) for a, b in zip(g, w))
        flagged.append(int(sum(g[0].sum() for g in got)))
        return got

    monkeypatch.setattr(checks, "_terms_flat", both)
    return flagged


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    kinds=st.lists(st.tuples(st.integers(0, 25), st.booleans(), st.booleans(), st.booleans()),
                   min_size=1, max_size=6),
    which=st.integers(0, len(PARAMS) - 1),
)  # fmt: skip
def test_compiled_checks_equal_the_numpy_steps(seed: int, kinds: list, which: int) -> None:
    assert jit.JIT  # numba is a dependency: the compiled loop against NumPy
    with pytest.MonkeyPatch.context() as mp:  # each batched check compared as it is made
        _compare_calls(mp)
        rng = np.random.default_rng(seed)
        plan_batch([_request(rng, n, f, s, h) for n, f, s, h in kinds], PARAMS[which])


def test_the_compared_calls_flag_collisions(monkeypatch: pytest.MonkeyPatch) -> None:
    """Dense requests: the comparison sees colliding and free candidates (it can fail)."""
    flagged = _compare_calls(monkeypatch)
    rng = np.random.default_rng(4)
    for r in range(30):
        plan_batch([_request(rng, 20, r % 2 == 0, r % 3 == 0, True) for _ in range(4)],
                   PARAMS[r % len(PARAMS)])
    assert len(flagged) > 0 and sum(flagged) > 0
