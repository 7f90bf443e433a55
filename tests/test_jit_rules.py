"""grdf.jit_rules: the compiled loops' element rules against NumPy's and Python's own, signed
zeros and NaN included (the plain-Python functions, and the compiled ones on the same
arguments)."""

from __future__ import annotations

import numpy as np

from grdf import jit_rules as jr

VALUES = [-0.0, 0.0, 1.0, -1.0, np.nan, np.inf]
BOUNDS = ((0.0, 1.0), (-0.0, 1.0), (-1.0, 0.0), (-1.0, -0.0))


def _same(got: float, want: float) -> bool:
    """Equal doubles, NaN equal to NaN, and the same sign bit."""
    return bool(np.array_equal([got], [want], equal_nan=True)
                and np.signbit(got) == np.signbit(want))


def test_maximum_and_minimum_are_numpys() -> None:
    for a in VALUES:
        for b in VALUES:
            for ours, theirs in ((jr.maximum, np.maximum), (jr.minimum, np.minimum)):
                want = float(theirs(np.array([a]), np.array([b]))[0])
                assert _same(ours.py_func(a, b), want), (ours, a, b)  # type: ignore[attr-defined]
                assert _same(ours(a, b), want), (ours, a, b)


def test_the_clips_are_numpys() -> None:
    for x in VALUES:
        for lo, hi in BOUNDS:
            cases = ((jr.clip_scalar, np.clip(np.array([x]), lo, hi)),
                     (jr.clamp, np.clip(np.array([x]), np.array([lo]), np.array([hi]))),
                     (jr.clamp, np.minimum(np.maximum(np.array([x]), lo), hi)))  # fmt: skip
            for ours, want in cases:
                assert _same(ours.py_func(x, lo, hi), float(want[0])), (ours, x, lo, hi)  # type: ignore[attr-defined]
                assert _same(ours(x, lo, hi), float(want[0])), (ours, x, lo, hi)


def test_py_min_and_py_max_are_pythons() -> None:
    for a in VALUES:
        for b in VALUES:
            for ours, theirs in ((jr.py_min, min), (jr.py_max, max)):
                assert _same(ours.py_func(a, b), theirs(a, b)), (ours, a, b)  # type: ignore[attr-defined]
                assert _same(ours(a, b), theirs(a, b)), (ours, a, b)
