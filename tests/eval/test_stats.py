"""Confidence intervals equal scipy's and hand computations; rates stay inside [0, 1]."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats

from grdf.eval.report import format_cell, summarise_records
from grdf.eval.stats import t_interval, wilson_interval


def test_wilson_by_hand() -> None:
    # 5 of 10: centre 0.5, half 1.96/(1 + 1.96^2/10) * sqrt(0.025 + 1.96^2/400) = 0.2634
    w = wilson_interval(5, 10)
    assert (w.low, w.high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    # 0 of 10: [0, z^2 / (n + z^2)] = [0, 3.8415 / 13.8415]
    w0 = wilson_interval(0, 10)
    assert w0.low == 0.0 and w0.high == pytest.approx(0.27753, abs=1e-5)


@given(st.integers(1, 500).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_equals_scipy_and_stays_in_unit_interval(kn: tuple[int, int]) -> None:
    k, n = kn
    w = wilson_interval(k, n)
    ref = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
    assert (w.low, w.high) == pytest.approx((ref.low, ref.high), abs=1e-12)
    assert 0.0 <= w.low <= w.mean <= w.high <= 1.0


@given(st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=40))
def test_t_interval_equals_scipy(values: list[float]) -> None:
    v = np.array(values)
    s = t_interval([*values, None, float("nan")])  # missing values are dropped
    assert s.n == v.size and s.mean == pytest.approx(v.mean(), abs=1e-9)
    if v.std() > 1e-6:
        lo, hi = stats.t.interval(0.95, v.size - 1, loc=v.mean(), scale=stats.sem(v))
        assert (s.low, s.high) == pytest.approx((lo, hi), rel=1e-9, abs=1e-9)


def test_small_sample_rate_row_uses_wilson() -> None:
    # the example: 1 collision in 2 episodes gave "0.500 ± 6.353" with Student t
    recs = [{"method": "m", "seed": 0, "collision": 1.0}, {"method": "m", "seed": 1,
                                                           "collision": 0.0}]
    s = summarise_records(recs, ["m"], "cut-in")["m"]["collision"]
    assert s["interval"] == "wilson" and 0.0 <= s["low"] < 0.5 < s["high"] <= 1.0
    assert format_cell(s) == "0.500 [0.09, 0.91]"
    assert math.isnan(t_interval([1.0]).low)  # one value: no interval
