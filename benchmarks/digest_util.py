"""What the digest scripts (planner_digest.py, loop_digest.py) share: hashing arrays."""

from __future__ import annotations

from typing import Any

import numpy as np

STATE_FIELDS = ("x", "y", "speed", "heading", "accel", "steering", "active", "lane")


def update_hash(h: Any, *arrays: Any) -> None:
    """Feed arrays (their shape, dtype and bytes) into hash ``h``."""
    for a in arrays:
        arr = np.ascontiguousarray(np.asarray(a))
        h.update(repr(arr.shape).encode() + arr.dtype.str.encode())
        h.update(arr.tobytes())
