"""Significance tests of one method against another on the same seeds, and Holm's correction.

Every method runs the same seeded episodes, so per-episode metrics are paired by seed:

- a 0/1 per episode (collision): exact McNemar test, the two-sided binomial test of the
  discordant pairs (b, c) against p = 1/2;
- a number per episode (average speed, minimum TTC, average distance): Wilcoxon
  signed-rank test on the seeds where both are defined;
- per split, not per episode (formation success and formation time: the methods split in
  different episodes and different numbers of times, so there is nothing to pair): Fisher's
  exact test on the pooled 2 x 2 table of restored / not restored, and the Mann-Whitney U
  test on the formation times of the restored splits.

All tests are two-sided (scipy.stats); whether the paper's direction holds is read from the
estimates, and the p-values of a family of comparisons are corrected by Holm's step-down
method.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from grdf.eval.stats import scipy_stats


class TestResult(NamedTuple):
    """A two-sided test: its name, p-value (NaN when it cannot be computed) and sample size."""

    name: str
    p: float
    n: int  # pairs (paired tests) or observations in both groups together
    note: str = ""  # why there is no p-value, or the counts behind it


def mcnemar_exact(a: Sequence[int], b: Sequence[int]) -> TestResult:
    """Exact McNemar test of paired 0/1 outcomes: binomial test of the discordant pairs."""
    x, y = np.asarray(a, dtype=int), np.asarray(b, dtype=int)
    only_a = int(np.sum((x == 1) & (y == 0)))
    only_b = int(np.sum((x == 0) & (y == 1)))
    note = f"discordant pairs {only_a} / {only_b}"
    if only_a + only_b == 0:
        return TestResult("McNemar exact", 1.0, int(x.size), note)
    p = scipy_stats().binomtest(only_a, only_a + only_b, 0.5).pvalue
    return TestResult("McNemar exact", float(p), int(x.size), note)


def wilcoxon_paired(a: Sequence[float], b: Sequence[float]) -> TestResult:
    """Wilcoxon signed-rank test of paired numbers (pairs with a missing value dropped)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    d = x[keep] - y[keep]
    if d.size == 0:
        return TestResult("Wilcoxon signed-rank", float("nan"), 0, "no pair with both values")
    if not np.any(d != 0):
        return TestResult("Wilcoxon signed-rank", 1.0, int(d.size), "all pairs equal")
    p = scipy_stats().wilcoxon(x[keep], y[keep], alternative="two-sided").pvalue
    return TestResult("Wilcoxon signed-rank", float(p), int(d.size))


def fisher_pooled(success_a: int, fail_a: int, success_b: int, fail_b: int) -> TestResult:
    """Fisher's exact test of two pooled success / failure counts."""
    n = success_a + fail_a + success_b + fail_b
    note = f"{success_a}/{success_a + fail_a} vs {success_b}/{success_b + fail_b}"
    if success_a + fail_a == 0 or success_b + fail_b == 0:
        return TestResult("Fisher exact", float("nan"), n, "no decided split on one side")
    p = scipy_stats().fisher_exact([[success_a, fail_a], [success_b, fail_b]]).pvalue
    return TestResult("Fisher exact", float(p), n, note)


def mann_whitney(a: Sequence[float], b: Sequence[float]) -> TestResult:
    """Mann-Whitney U test of two independent samples."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size == 0 or y.size == 0:
        return TestResult("Mann-Whitney U", float("nan"), int(x.size + y.size),
                          "no value on one side")
    p = scipy_stats().mannwhitneyu(x, y, alternative="two-sided").pvalue
    return TestResult("Mann-Whitney U", float(p), int(x.size + y.size))


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the order given (NaN stays NaN and does not
    count in the family)."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.size, np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    order = idx[np.argsort(p[idx], kind="stable")]
    m = order.size
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))  # monotone step-down
        out[i] = running
    return [float(v) for v in out]
