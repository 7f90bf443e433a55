"""NumPy's element rules as compiled scalar functions, for the loops of :mod:`grdf.jit`.

A compiled loop gives its NumPy reference's doubles only if every elementwise step decides
ties, signed zeros and NaN as NumPy does (checked on NumPy itself in
``tests/test_jit_rules.py``):

* ``np.maximum(a, b)`` / ``np.minimum(a, b)``: ``b`` when the two are equal, NaN when either
  is NaN (:func:`maximum`, :func:`minimum`);
* ``np.clip(x, lo, hi)`` with scalar bounds: ``x`` itself at a bound (:func:`clip_scalar`);
  with array bounds, and ``grdf.sim.idm.clamp``: ``minimum(maximum(x, lo), hi)``
  (:func:`clamp`);
* Python's ``min(a, b)`` / ``max(a, b)``: ``a`` unless ``b`` is smaller / larger
  (:func:`py_min`, :func:`py_max`).

numba's cache keys a compiled function on its own file only: after editing this module,
delete the ``__pycache__`` folders of the kernel modules (a fresh clone has none).
"""

from __future__ import annotations

from grdf.jit import compiled

__all__ = ["clamp", "clip_scalar", "maximum", "minimum", "py_max", "py_min"]


@compiled
def maximum(a: float, b: float) -> float:
    """``np.maximum`` of two doubles: ``b`` when equal, NaN when either is NaN."""
    return a if (a > b or a != a) else b


@compiled
def minimum(a: float, b: float) -> float:
    """``np.minimum`` of two doubles: ``b`` when equal, NaN when either is NaN."""
    return a if (a < b or a != a) else b


@compiled
def clip_scalar(x: float, lo: float, hi: float) -> float:
    """``np.clip(x, lo, hi)`` with scalar bounds: ``x`` itself at a bound."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@compiled
def clamp(x: float, lo: float, hi: float) -> float:
    """``np.minimum(np.maximum(x, lo), hi)``, also ``np.clip`` with array bounds."""
    return minimum(maximum(x, lo), hi)


@compiled
def py_min(a: float, b: float) -> float:
    """Python's ``min(a, b)``: ``a`` unless ``b`` is smaller."""
    return b if b < a else a


@compiled
def py_max(a: float, b: float) -> float:
    """Python's ``max(a, b)``: ``a`` unless ``b`` is larger."""
    return b if b > a else a
