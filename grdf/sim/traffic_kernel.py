"""The traffic upkeep's safe-insertion test as one compiled loop.

:func:`insertion_loop` is :func:`grdf.sim.traffic.insertion_speed` on the members of a
lane as :func:`grdf.sim.drivers.lane_members` finds them (optionally only those where the
ramp exists): the nearest member ahead and behind the newcomer, both bumper gaps, and the
speed range that lets each party shed its closing speed.  Every value is the same IEEE
operation on the same operands in the same order: Python's ``min`` / ``max`` as the
reference uses them, the first of equal positions as ``argmin`` / ``argmax`` picks it,
``sqrt`` the C library's (NumPy's), so the speeds are the same doubles
(``tests/sim/test_traffic_kernel.py``; ``benchmarks/loop_digest.py`` on whole episodes).
"""

from __future__ import annotations

import math

import numpy as np

from grdf.jit import compiled
from grdf.jit_rules import py_max as _py_max
from grdf.jit_rules import py_min as _py_min

__all__ = ["insertion_loop"]

# the constants' order in ``c``
(X, DESIRED, MIN_GAP, STOP_AT, LANE, LANE_WIDTH, BLINKER, RAMP_ONLY, RAMP_START, MERGE_END,
 REAR_OVERHANG, LENGTH, DECEL, JAM) = range(14)
N_CONSTANTS = 14
ON_LANE_MARGIN = 1.0  # [m] grdf.sim.neighbours.ON_LANE_MARGIN


@compiled
def _is_member(i: int, slots: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
               c: np.ndarray) -> bool:
    """Whether slot ``i`` counts on the lane (``lane_members``; on the ramp only where
    it exists, with RAMP_ONLY)."""
    active, x, yc, target = slots
    if not active[i]:
        return False
    lane = int(c[LANE])
    on = abs(yc[i] - c[LANE_WIDTH] * lane) <= 0.5 * c[LANE_WIDTH] + ON_LANE_MARGIN
    if c[BLINKER] != 0.0:
        on = on or target[i] == lane
    if c[RAMP_ONLY] != 0.0:
        on = on and x[i] >= c[RAMP_START] and x[i] <= c[MERGE_END]
    return on


@compiled
def insertion_loop(slots: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                   body: tuple[np.ndarray, np.ndarray, np.ndarray],
                   c: np.ndarray) -> float:
    """The newcomer's speed at rear axle ``c[X]``, NaN where it cannot enter; ``slots``
    the vehicles' active flags, x, body-centre y and target lanes, ``body`` their rear
    overhang, length and speed, ``c`` the constants in the order above."""
    x = slots[1]
    overhang, length, speed = body
    front_rear = c[X] - c[REAR_OVERHANG]
    ahead, behind = -1, -1
    for i in range(x.size):
        if not _is_member(i, slots, c):
            continue
        if x[i] > c[X]:
            if ahead < 0 or x[i] < x[ahead]:
                ahead = i
        elif x[i] <= c[X]:
            if behind < 0 or x[i] > x[behind]:
                behind = i
    v_hi, v_lo = c[DESIRED], 0.0
    room = c[STOP_AT] - (front_rear + c[LENGTH])
    if math.isfinite(room):
        v_hi = _py_min(v_hi, math.sqrt(2.0 * c[DECEL] * _py_max(room - c[JAM], 0.0)))
    if ahead >= 0:
        gap = x[ahead] - overhang[ahead] - (front_rear + c[LENGTH])
        if gap < c[MIN_GAP]:
            return np.nan
        v_hi = _py_min(v_hi, speed[ahead] + math.sqrt(2.0 * c[DECEL] * _py_max(gap - c[JAM], 0.0)))
    if behind >= 0:
        gap = front_rear - (x[behind] - overhang[behind] + length[behind])
        if gap < c[MIN_GAP]:
            return np.nan
        v_lo = speed[behind] - math.sqrt(2.0 * c[DECEL] * _py_max(gap - c[JAM], 0.0))
    if v_lo > v_hi:
        return np.nan
    return _py_max(v_hi, 0.0)
