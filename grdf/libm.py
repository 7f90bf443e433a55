"""The C library's elementary functions on arrays: the same doubles on every CPU.

NumPy computes some elementary functions of float64 arrays with its own SIMD code where the
CPU has AVX-512 (NumPy's ``X86_V4``) and calls the C library elsewhere.  The two differ in
the last bit.  On 200,000 arguments each (2026-12-24, an AMD EPYC with AVX512_ICL, NumPy
2.x), ``np.power`` differed from the C library's ``pow`` for 5 % of them, ``np.exp`` 4.7 %,
``np.log`` 0.1 %, ``np.tan`` 0.6 %, ``np.arcsin`` 8.4 %, ``np.arctan`` 0.1 %, ``np.tanh`` 25 %
and ``np.arctan2`` 1.6 % (over scales 1e-8..30); ``sin``, ``cos``, ``hypot`` and ``sqrt``
agreed.  The compiled
loops (:mod:`grdf.jit`) call the C library.  With NumPy's functions, a NumPy step would give
other doubles than its loop on such a CPU, and an episode other doubles than on a CPU
without AVX-512.

Each function here is NumPy's of the same name computed by the C library element by
element: a float64 ufunc compiled by numba (:func:`grdf.jit.vectorized`; broadcasting,
scalars and ``out=`` as NumPy's), built on its first call.  Without numba it is NumPy's own
function: there are no compiled loops to agree with then.  The inputs are cast to float64.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["arcsin", "arctan", "arctan2", "array_power", "exp", "log", "power", "tan", "tanh"]


def _power(x: float, y: float) -> float:
    return x**y  # (numba: the C library's pow)


def _exp(x: float) -> float:
    return math.exp(x)


def _log(x: float) -> float:
    return math.log(x)


def _tan(x: float) -> float:
    return math.tan(x)


def _arcsin(x: float) -> float:
    return math.asin(x)


def _arctan(x: float) -> float:
    return math.atan(x)


def _arctan2(y: float, x: float) -> float:
    return math.atan2(y, x)


def _tanh(x: float) -> float:
    return math.tanh(x)


_SCALAR: dict[str, tuple[Callable[..., float], int, Any]] = {
    "power": (_power, 2, np.power), "exp": (_exp, 1, np.exp), "log": (_log, 1, np.log),
    "tan": (_tan, 1, np.tan), "arcsin": (_arcsin, 1, np.arcsin),
    "arctan": (_arctan, 1, np.arctan), "arctan2": (_arctan2, 2, np.arctan2),
    "tanh": (_tanh, 1, np.tanh),
}


@functools.cache
def ufunc(name: str) -> Any:
    """The ufunc behind the function ``name`` (numba's, or NumPy's without numba)."""
    from grdf import jit  # (numba's import takes 0.3 s: on first use)

    fn, nargs, numpy_fn = _SCALAR[name]
    compiled = jit.vectorized(fn, nargs)
    return numpy_fn if compiled is None else compiled


def power(x: ArrayLike, y: ArrayLike, out: np.ndarray | None = None) -> Any:
    """``np.power(x, y)`` by the C library's ``pow``."""
    return ufunc("power")(x, y, out=out)


# NumPy's ``**`` of an array and one of these exponents is an exact operation (its fast
# paths: ones, a copy, the reciprocal, sqrt, the square), not np.power
_EXACT_EXPONENTS = (0.0, 1.0, -1.0, 0.5, 2.0)


def array_power(x: Any, y: float) -> Any:
    """``x ** y`` with a scalar exponent, by the C library's ``pow`` where NumPy's operator
    would call ``np.power`` on an array.  NumPy's exact fast paths (``y`` = 0, 1, -1, 0.5,
    2) and bases that are not arrays (Python's and NumPy's scalar powers call the C library)
    keep the operator itself."""
    if not isinstance(x, np.ndarray) or float(y) in _EXACT_EXPONENTS:
        return x**y
    return power(x, y)


def exp(x: ArrayLike, out: np.ndarray | None = None) -> Any:
    """``np.exp(x)`` by the C library's ``exp``."""
    return ufunc("exp")(x, out=out)


def log(x: ArrayLike, out: np.ndarray | None = None) -> Any:
    """``np.log(x)`` by the C library's ``log`` (NaN below 0, -inf at 0)."""
    return ufunc("log")(x, out=out)


def tan(x: ArrayLike, out: np.ndarray | None = None) -> Any:
    """``np.tan(x)`` by the C library's ``tan``."""
    return ufunc("tan")(x, out=out)


def arcsin(x: ArrayLike, out: np.ndarray | None = None) -> Any:
    """``np.arcsin(x)`` by the C library's ``asin`` (NaN outside [-1, 1])."""
    return ufunc("arcsin")(x, out=out)


def arctan(x: ArrayLike, out: np.ndarray | None = None) -> Any:
    """``np.arctan(x)`` by the C library's ``atan``."""
    return ufunc("arctan")(x, out=out)


def arctan2(y: ArrayLike, x: ArrayLike, out: np.ndarray | None = None) -> Any:
    """``np.arctan2(y, x)`` by the C library's ``atan2``."""
    return ufunc("arctan2")(y, x, out=out)


def tanh(x: ArrayLike, out: np.ndarray | None = None) -> Any:
    """``np.tanh(x)`` by the C library's ``tanh``."""
    return ufunc("tanh")(x, out=out)
