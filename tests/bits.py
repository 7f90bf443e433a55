"""The one comparison the compiled loops' tests make: the same doubles, bit for bit."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def same_doubles(a: ArrayLike, b: ArrayLike) -> bool:
    """Whether ``a`` and ``b`` have the same dtype, shape and bytes (signed zeros and NaN
    payloads included)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
