"""Compiled loops: numba's ``njit`` where numba is installed, the plain function elsewhere.

A module of compiled loops decorates them with :func:`compiled` and its callers ask
:data:`JIT` whether to call them or to run their NumPy steps instead (the loops as plain
Python are correct but slow).  Every loop gives its NumPy reference's doubles bit for bit
(each module's docstring says how; its tests check it), so whether numba is installed
changes the speed only, never a result.  ``cache=True``: the machine code is kept beside the
module, so a later process loads it in a fraction of a second instead of compiling for
seconds.  Import such a module on first use: numba's import alone takes 0.3 s.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

try:
    import numba
except ImportError:  # the callers run their NumPy steps then
    numba = None  # type: ignore[assignment]

__all__ = ["JIT", "compiled", "vectorized"]

JIT = numba is not None  # [-] the loops are compiled (else plain, slow Python)
F = TypeVar("F", bound=Callable[..., Any])


def compiled(fn: F) -> F:
    """``fn`` compiled by numba on its first call (kept in numba's cache), or ``fn``."""
    return fn if numba is None else numba.njit(cache=True)(fn)  # type: ignore[return-value]


def vectorized(fn: Callable[..., float], nargs: int) -> Any:
    """``fn``, a function of ``nargs`` doubles, as a NumPy ufunc of float64 compiled by numba
    (``numba.vectorize``, kept in numba's cache: broadcasting and ``out=`` as any ufunc), or
    None where numba is not installed."""
    if numba is None:
        return None
    return numba.vectorize([f"float64({', '.join(['float64'] * nargs)})"], cache=True)(fn)
