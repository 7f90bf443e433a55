"""The lateral actions of every CAV: keep (0), left (1), right (2), and what they mean.

An action is the target lane relative to the CAV's *nearest* lane c (the lane whose centre is
closest to its y): code 0 targets c, code 1 targets c - 1 (left: lane 0 is the leftmost), code
2 targets c + 1.

A CAV **in mid lane change** has only two actions, *continue* and *abort* (the third code is
pruned, counted as ``mid_change``):

* not yet across the lane line (its communicated target lane t differs from c): continue is
  the code of t (1 or 2), abort is 0 (stay in c, the lane it is leaving);
* across the line but still settling (t = c and |y - centre(c)| > ``settle_tol``): continue is
  0, abort is the code of the side it came from (1 when it is left of the centre of c).

``continuing[i]`` is the continue code (-1 for a CAV not changing lanes).  An action whose
target lane differs from the communicated target lane is a *new* lane change (it pays the
lane-change cost of the profits); continuing never pays, aborting pays the abort cost.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["ActionSet", "LANE_OFFSET", "action_set", "flat_actions", "nearest_lane"]

LANE_OFFSET = np.array([0, -1, 1], dtype=np.int64)  # keep, left, right
_CODES = np.arange(3)[None, :]  # (1, 3) the action codes


class ActionSet(NamedTuple):
    """Per CAV and action code: target lane and the structural pruning."""

    target: NDArray[np.int64]  # (n, 3) target lane of each code (may lie off the road)
    current: NDArray[np.int64]  # (n,) nearest lane
    changing: NDArray[np.bool_]  # (n,) in mid lane change
    continuing: NDArray[np.int64]  # (n,) code meaning "continue" (-1 when not changing)
    off_road: NDArray[np.bool_]  # (n, 3) target lane outside the main road
    mid_change: NDArray[np.bool_]  # (n, 3) the third code of a CAV in mid lane change
    new_change: NDArray[np.bool_]  # (n, 3) target differs from the communicated target lane
    abort: NDArray[np.bool_]  # (n, 3) the abort code of a CAV in mid lane change
    enters: NDArray[np.bool_]  # (n, 3) target differs from the nearest lane (gap check)

    @property
    def allowed(self) -> NDArray[np.bool_]:
        """(n, 3) actions left after the structural pruning (road edges, mid lane change)."""
        return ~(self.off_road | self.mid_change)


def nearest_lane(y: NDArray[np.floating], lane_width: float, lanes_count: int) -> NDArray[np.int64]:
    """Index of the main-road lane whose centre is nearest to each y (clipped to the road)."""
    lane = np.floor(np.asarray(y, dtype=np.float64) / lane_width + 0.5)
    return np.minimum(np.maximum(lane, 0), lanes_count - 1).astype(np.int64)


def _discrete_state(y: list[float], t: list[int], lanes_count: int, lane_width: float,
                    settle_tol: float) -> tuple[tuple[int, int, int], ...]:
    """Per CAV (nearest lane c, communicated target t, settling side): 0 not settling, 1
    across the line left of the centre of c, 2 right of it.  The same doubles as
    :func:`nearest_lane` (floor(y / w + 0.5), clipped) and y - c w, in scalar arithmetic."""
    out = []
    for yi, ti in zip(y, t, strict=True):
        c = min(max(math.floor(yi / lane_width + 0.5), 0), lanes_count - 1)
        offset = yi - c * lane_width
        side = 0 if ti != c or not abs(offset) > settle_tol else (1 if offset < 0.0 else 2)
        out.append((c, ti, side))
    return tuple(out)


@lru_cache(maxsize=4096)
def _action_table(state: tuple[tuple[int, int, int], ...], lanes_count: int) -> ActionSet:
    """The (read-only) action set of a discrete state (:func:`_discrete_state`)."""
    c = np.array([s[0] for s in state], dtype=np.int64)
    t = np.array([s[1] for s in state], dtype=np.int64)
    side = np.array([s[2] for s in state], dtype=np.int64)
    target = c[:, None] + LANE_OFFSET[None, :]
    before_line = t != c
    settling = side > 0
    changing = before_line | settling
    # before the line: continue towards t (1 left, 2 right), abort = 0; settling: continue 0,
    # abort back to the side it came from; not changing: -1
    cont = np.where(before_line, np.where(t < c, 1, 2), np.where(settling, 0, -1))
    abort = np.where(before_line, 0, np.where(settling, side, -1))
    codes = _CODES
    mid = changing[:, None] & (codes != cont[:, None]) & (codes != abort[:, None])
    off = (target < 0) | (target >= lanes_count)
    out = ActionSet(target, c, changing, cont.astype(np.int64), off, mid, target != t[:, None],
                    changing[:, None] & (codes == abort[:, None]), target != c[:, None])  # fmt: skip
    for a in out:
        a.setflags(write=False)
    return out


def action_set(
    y: NDArray[np.floating],
    target_lane: NDArray[np.integer],
    lanes_count: int,
    lane_width: float,
    settle_tol: float,
) -> ActionSet:
    """The action set of every CAV from its y [m] and communicated target lane (docstring).

    The arrays are read-only: one table per discrete state (nearest lanes, targets, settling
    sides), cached.
    """
    ys = np.asarray(y, dtype=np.float64).tolist()
    ts = np.asarray(target_lane, dtype=np.int64).tolist()
    state = _discrete_state(ys, ts, int(lanes_count), float(lane_width), float(settle_tol))
    return _action_table(state, int(lanes_count))


@lru_cache(maxsize=16)
def _offsets(n: int) -> NDArray[np.int64]:
    """(n,) read-only 3 i."""
    out = 3 * np.arange(n, dtype=np.int64)
    out.setflags(write=False)
    return out


def flat_actions(codes: NDArray[np.integer]) -> NDArray[np.int64]:
    """(A, n) flat index 3 i + a_i of every row's actions in a per-CAV (n, 3) table (so
    ``table.reshape(-1).take(flat_actions(codes))`` gathers an action table per row)."""
    return np.add(codes, _offsets(codes.shape[1]), dtype=np.int64)
