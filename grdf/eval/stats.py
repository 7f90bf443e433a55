"""Confidence intervals of the evaluation: Student t for means, Wilson for proportions."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any, NamedTuple

import numpy as np

LEVEL = 0.95  # [-] confidence level of every interval in the tables


def scipy_stats() -> Any:
    """scipy.stats, imported on first use: it takes 0.4 s, which the command line's help and
    refusals need not pay (the intervals here and the tests of grdf.eval.paired use it)."""
    from scipy import stats

    return stats


class Interval(NamedTuple):
    """An estimate with its confidence interval [low, high] and the method that gave it."""

    mean: float  # the estimate (mean, or share for a proportion); NaN without data
    low: float
    high: float
    n: int  # observations behind it
    method: str  # "t" (Student t on the mean) or "wilson" (Wilson score, a proportion)


def finite(values: Iterable[float | None]) -> np.ndarray:
    """The finite values among ``values`` (None, NaN and inf dropped) as an array."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    return v[np.isfinite(v)]


def t_interval(values: Iterable[float | None], level: float = LEVEL) -> Interval:
    """Mean and Student-t interval of the finite values (NaN bounds with fewer than two)."""
    v = finite(values)
    nan = float("nan")
    if v.size == 0:
        return Interval(nan, nan, nan, 0, "t")
    mean = float(v.mean())
    if v.size == 1:
        return Interval(mean, nan, nan, 1, "t")
    half = float(scipy_stats().t.ppf(0.5 + level / 2, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return Interval(mean, mean - half, mean + half, int(v.size), "t")


def wilson_interval(successes: int, n: int, level: float = LEVEL) -> Interval:
    """Share ``successes / n`` and its Wilson score interval (inside [0, 1] for every n)."""
    nan = float("nan")
    if n == 0:
        return Interval(nan, nan, nan, 0, "wilson")
    z = float(scipy_stats().norm.ppf(0.5 + level / 2))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # Exactly 0 at k = 0 and 1 at k = n (rounding would leave 1e-18 off).
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return Interval(p, low, high, n, "wilson")
