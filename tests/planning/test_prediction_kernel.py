"""grdf.planning.prediction_kernel: the compiled constant-acceleration prediction gives
predict_constant_accel_numpy's doubles, bit for bit, with braking, stopped, reversing and
signed-zero inputs."""

from __future__ import annotations

import numpy as np
import pytest
from bits import same_doubles
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf import jit
from grdf.planning import prediction_kernel as pk
from grdf.planning.prediction import predict_constant_accel, predict_constant_accel_numpy


def _inputs(seed: int, n: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-50.0, 150.0, n)
    vx = rng.choice([0.0, -0.0, -1.0, 1e-12, 12.0, 30.0], n) * rng.choice([1.0, 0.5], n)
    ax = rng.choice([0.0, -0.0, -1e-12, -3.0, -9.0, 2.0], n)
    t = np.arange(int(rng.integers(1, 60))) * float(rng.choice([0.1, 0.2]))
    return x, vx, ax, t


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(0, 40))
def test_compiled_prediction_equals_numpy(seed: int, n: int) -> None:
    assert jit.JIT
    args = _inputs(seed, n)
    for a, b in zip(predict_constant_accel(*args), predict_constant_accel_numpy(*args)):
        assert same_doubles(a, b)


def test_braking_vehicles_stop_and_stay() -> None:
    pos, vel, acc = predict_constant_accel_numpy(np.zeros(1), np.array([10.0]),
                                                 np.array([-5.0]), np.arange(50) * 0.1)
    assert vel[-1, 0] == 0.0 and acc[-1, 0] == 0.0 and pos[-1, 0] == 10.0  # v^2 / 2a


def test_the_plain_python_loop_equals_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("_maximum", "_minimum", "constant_accel_loop"):
        fn = getattr(pk, name)
        assert hasattr(fn, "py_func")
        monkeypatch.setattr(pk, name, fn.py_func)
    args = _inputs(3, 25)
    for a, b in zip(predict_constant_accel(*args), predict_constant_accel_numpy(*args)):
        assert a.tobytes() == b.tobytes()
