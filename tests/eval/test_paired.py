"""The paired tests and Holm's correction on hand-made samples, against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from grdf.eval.paired import fisher_pooled, holm, mann_whitney, mcnemar_exact, wilcoxon_paired


def test_mcnemar_exact_by_hand() -> None:
    # 5 pairs where only a collides, 1 where only b does, 4 concordant:
    # p = 2 P(X <= 1), X ~ Bin(6, 1/2) = 2 (1 + 6) / 64
    a = [1, 1, 1, 1, 1, 0, 1, 0, 0, 0]
    b = [0, 0, 0, 0, 0, 1, 1, 0, 0, 0]
    r = mcnemar_exact(a, b)
    assert r.p == pytest.approx(14 / 64) and r.n == 10 and "5 / 1" in r.note
    assert mcnemar_exact([1, 0], [1, 0]).p == 1.0  # no discordant pair


def test_wilcoxon_exact_by_hand() -> None:
    # five pairs, all differences positive and distinct: W- = 0, the one most extreme of 2^5
    # sign patterns on each side: p = 2 / 32
    r = wilcoxon_paired([2.0, 4.0, 6.0, 8.0, 10.0, math.nan], [1.0, 2.0, 3.0, 4.0, 5.0, 1.0])
    assert r.p == pytest.approx(2 / 32) and r.n == 5  # the pair with a NaN is dropped
    assert wilcoxon_paired([1.0, 2.0], [1.0, 2.0]).p == 1.0
    assert math.isnan(wilcoxon_paired([math.nan], [1.0]).p)


def test_fisher_and_mann_whitney_by_hand() -> None:
    # [[3, 0], [0, 3]]: of the C(6, 3) = 20 tables with these margins, this one and its
    # mirror are the most extreme: p = 2 / 20
    assert fisher_pooled(3, 0, 0, 3).p == pytest.approx(0.1)
    assert math.isnan(fisher_pooled(0, 0, 2, 1).p)
    # x all below y: U = 0, 2 of the C(6, 3) = 20 orderings as extreme: p = 0.1
    assert mann_whitney([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]).p == pytest.approx(0.1)


def test_holm_by_hand() -> None:
    # sorted 0.01, 0.03, 0.04 times 3, 2, 1 = 0.03, 0.06, 0.04 -> monotone 0.03, 0.06, 0.06
    assert holm([0.01, 0.04, 0.03, math.nan]) == pytest.approx([0.03, 0.06, 0.06, math.nan],
                                                               nan_ok=True)
    assert holm([0.9, 0.8]) == [1.0, 1.0]


@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=30))
def test_holm_is_monotone_and_at_least_the_raw_p(p: list[float]) -> None:
    adj = np.array(holm(p))
    raw = np.array(p)
    assert np.all(adj >= raw - 1e-15) and np.all(adj <= 1.0)
    order = np.argsort(raw, kind="stable")
    assert np.all(np.diff(adj[order]) >= -1e-15)
