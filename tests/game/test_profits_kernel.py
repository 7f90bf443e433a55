"""grdf.game.profits_kernel: the compiled safety profit gives safety_numpy's doubles, bit for
bit, on random scenes and parameters (every joint action of the platoon as one coalition)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from joint_scene import every_joint_action

from grdf import jit
from grdf.game.prediction import PredictionParams
from grdf.game.profits import ProfitParams, safety, safety_numpy
from grdf.risk.field import RiskFieldParams


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 4), n_others=st.integers(0, 30),
       k1=st.sampled_from([1.0, 2.0, 1.5, 3.0]), k2=st.floats(0.0, 0.2),
       k_tau=st.sampled_from([1.0, 0.5]), k_d=st.sampled_from([1.0, 2.0]),
       w_ris=st.floats(0.0, 3.0))  # fmt: skip
def test_compiled_safety_equals_numpy_bit_for_bit(seed: int, n: int, n_others: int, k1: float,
                                                  k2: float, k_tau: float, k_d: float,
                                                  w_ris: float) -> None:
    assert jit.JIT  # numba is a dependency: the compiled loop against NumPy
    s = every_joint_action(np.random.default_rng(seed), n, n_others, PredictionParams())
    p = dataclasses.replace(ProfitParams(), k_tau=k_tau, k_d=k_d, w_ris=w_ris,
                            risk=dataclasses.replace(RiskFieldParams(), k1=k1, k2=k2))  # fmt: skip
    got = safety(s.pred, s.others, s.view, p)
    want = safety_numpy(s.pred, s.others, s.view, p)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert got.tobytes() == want.tobytes()  # on every CPU: the field's exp is grdf.libm's


def test_the_risk_field_matters_in_these_scenes() -> None:
    """Without the field (w_ris = 0) the profits differ: the comparison covers it."""
    s = every_joint_action(np.random.default_rng(2), 3, 25, PredictionParams())
    with_field = safety(s.pred, s.others, s.view, ProfitParams())
    without = safety(s.pred, s.others, s.view, dataclasses.replace(ProfitParams(), w_ris=0.0))
    assert not np.array_equal(with_field, without)


def test_without_numba_the_numpy_steps_run(monkeypatch: pytest.MonkeyPatch) -> None:
    s = every_joint_action(np.random.default_rng(4), 3, 10, PredictionParams())
    want = safety(s.pred, s.others, s.view, ProfitParams())
    monkeypatch.setattr(jit, "JIT", False)
    assert safety(s.pred, s.others, s.view, ProfitParams()).tobytes() == want.tobytes()
