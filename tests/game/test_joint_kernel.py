"""grdf.game.joint_kernel: the compiled joint prediction gives predict_joint_numpy's doubles,
bit for bit, on random scenes (every joint action of the platoon as one coalition)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from joint_scene import every_joint_action

from grdf import jit
from grdf.game import joint_kernel
from grdf.game.prediction import (
    JointPrediction,
    PredictionParams,
    predict_joint,
    predict_joint_numpy,
)


def _bits(a: np.ndarray) -> bytes:
    """The array's bytes in C order (floats compared bit for bit: -0.0 is not 0.0)."""
    return np.ascontiguousarray(a).tobytes()


def _assert_same(got: JointPrediction, want: JointPrediction) -> None:
    for name, g, w in zip(want._fields, got, want):
        g, w = np.asarray(g), np.asarray(w)
        assert (g.shape, g.dtype) == (w.shape, w.dtype), name
        assert _bits(g) == _bits(w), name


def test_numba_compiles_the_loop_here() -> None:
    """CI installs numba (a dependency): the comparisons below are compiled against NumPy."""
    assert jit.JIT
    assert hasattr(joint_kernel.joint_loop, "py_func")  # a numba dispatcher


PARAMS = {
    "default": PredictionParams(),
    "k_gap 0.5, short horizon": PredictionParams(k_gap=0.5, horizon=2.0, dt=0.5),
    "long horizon, fine step": PredictionParams(horizon=6.0, dt=0.25, idm_time_gap=0.0),
}


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 4), n_others=st.integers(0, 30),
       params=st.sampled_from(sorted(PARAMS)))  # fmt: skip
def test_compiled_equals_numpy_bit_for_bit(seed: int, n: int, n_others: int, params: str) -> None:
    p = PARAMS[params]
    s = every_joint_action(np.random.default_rng(seed), n, n_others, p)
    want = predict_joint_numpy(s.view, s.codes, s.lanes, s.lat, s.others, p)
    _assert_same(s.pred, want)  # s.pred is predict_joint's, the compiled loop's


def test_the_loop_as_plain_python_gives_the_same() -> None:
    """The kernel's source run by the interpreter (numba's ``py_func``) gives the NumPy
    steps' doubles too: the compiled code is that Python's meaning, not an artefact of
    compilation (and a wrong line in the source shows here without the compiler)."""
    p = PredictionParams()
    for seed in range(4):
        s = every_joint_action(np.random.default_rng(seed), 3, 25, p)
        want = predict_joint_numpy(s.view, s.codes, s.lanes, s.lat, s.others, p)
        half = 0.5 * float(s.view.width)
        o_half = half + 0.5 * np.asarray(s.view.others.width, dtype=np.float64)
        out = joint_kernel.joint_loop.py_func(  # type: ignore[attr-defined]
            np.ascontiguousarray(want.y), s.lanes.astype(np.int64), s.view.x.astype(np.float64),
            np.maximum(s.view.vx, 0.0), s.others.x, s.others.y, s.others.vx, o_half,
            joint_kernel.kernel_constants(p, half, float(s.view.length)), p.steps)
        assert out[0].shape == (p.steps + 1, s.codes.shape[0], 3)
        for got, ref in zip(out, (want.x, want.vx, want.gap, want.closing, want.front_member,
                                  want.reference)):  # fmt: skip
            assert _bits(got) == _bits(ref)


def test_without_numba_predict_joint_runs_the_numpy_steps(monkeypatch: pytest.MonkeyPatch) -> None:
    p = PredictionParams()
    s = every_joint_action(np.random.default_rng(3), 3, 10, p)
    monkeypatch.setattr(jit, "JIT", False)
    _assert_same(predict_joint(s.view, s.codes, s.lanes, s.lat, s.others, p), s.pred)


def test_another_idm_exponent_takes_the_numpy_steps() -> None:
    """The compiled loop writes IDM's free-road term for delta = 4 only."""
    p = dataclasses.replace(PredictionParams(), idm_delta=2.0)
    s = every_joint_action(np.random.default_rng(5), 3, 10, p)
    _assert_same(s.pred, predict_joint_numpy(s.view, s.codes, s.lanes, s.lat, s.others, p))
