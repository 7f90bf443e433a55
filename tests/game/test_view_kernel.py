"""grdf.game.view_kernel: the compiled Eq. 2 messages equal eq2_states_numpy's, bit for bit,
on random scenes with random steering, headings and accelerations."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf import jit
from grdf.game import view_kernel as vk
from grdf.game.scene import random_scene
from grdf.game.view import eq2_states, eq2_states_numpy
from grdf.sim.interface import ControlInput


def _input(seed: int, n: int, n_others: int) -> ControlInput:
    rng = np.random.default_rng(seed)
    inp = random_scene(rng, n, n_others, spread=0.5)
    m = inp.x.size
    return dataclasses.replace(
        inp, steering=rng.normal(0.0, 0.1, m), heading=rng.normal(0.0, 0.2, m),
        accel=rng.choice([0.0, -0.0, 2.0, -7.5], m), speed=rng.choice([0.0, -0.0, 25.0], m)
        * rng.random(m))  # fmt: skip


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 6), n_others=st.integers(0, 20))
def test_compiled_messages_equal_numpy(seed: int, n: int, n_others: int) -> None:
    assert jit.JIT
    inp = _input(seed, n, n_others)
    for idx in (np.asarray(inp.platoon, dtype=np.int64), np.arange(inp.x.size)[::-1]):
        got, want = eq2_states(inp, idx), eq2_states_numpy(inp, idx)
        assert got.dtype == want.dtype and got.shape == want.shape
        assert got.tobytes() == want.tobytes()


def test_the_plain_python_loop_equals_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    assert hasattr(vk.eq2_loop, "py_func")
    monkeypatch.setattr(vk, "eq2_loop", vk.eq2_loop.py_func)  # type: ignore[attr-defined]
    inp = _input(1, 4, 10)
    idx = np.arange(inp.x.size)
    assert eq2_states(inp, idx).tobytes() == eq2_states_numpy(inp, idx).tobytes()
