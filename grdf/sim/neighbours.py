"""Leader and follower of every vehicle in any lane, by sorting (no all-pairs scan).

A vehicle is *on* a lane when its reference point is within half a lane width plus
``margin`` of the lane's centre line (highway-env's ``on_lane(margin=1)``), so a car in
the middle of a lane change counts in both lanes, as in highway-env.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

NONE = -1  # index meaning "no vehicle"


class LaneOccupancy(NamedTuple):
    """Per lane: occupant indices sorted by x, and their sorted x."""

    order: tuple[np.ndarray, ...]  # per lane, int indices sorted by x
    xs: tuple[np.ndarray, ...]  # per lane, x of those indices
    member: np.ndarray  # (lanes, N) bool: vehicle is on lane


def lane_occupancy(
    x: np.ndarray,
    y: np.ndarray,
    active: np.ndarray,
    lane_y: np.ndarray,
    lane_width: float,
    lane_x_min: np.ndarray,
    lane_x_max: np.ndarray,
    margin: float = 1.0,
) -> LaneOccupancy:
    """Sort the vehicles on each lane by x (one ``argsort`` per lane)."""
    member = (
        active[None, :]
        & (np.abs(y[None, :] - lane_y[:, None]) <= 0.5 * lane_width + margin)
        & (x[None, :] >= lane_x_min[:, None])
        & (x[None, :] <= lane_x_max[:, None])
    )
    orders, xss = [], []
    for k in range(lane_y.shape[0]):
        idx = np.flatnonzero(member[k])
        o = idx[np.argsort(x[idx], kind="stable")]
        orders.append(o)
        xss.append(x[o])
    return LaneOccupancy(tuple(orders), tuple(xss), member)


def neighbours_in_lane(
    occ: LaneOccupancy, lane: np.ndarray, query: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Front and rear vehicle of each ``query`` vehicle on lane ``lane[k]``.

    Front: the nearest other vehicle with x >= x_query; rear: nearest with x < x_query
    (highway-env's ``Road.neighbour_vehicles`` rule).  ``NONE`` where there is none or
    the lane index is out of range.
    """
    front = np.full(query.shape, NONE, dtype=np.int64)
    rear = np.full(query.shape, NONE, dtype=np.int64)
    n_lanes = len(occ.order)
    for k in range(n_lanes):
        sel = np.flatnonzero(lane == k)
        if sel.size == 0 or occ.order[k].size == 0:
            continue
        q = query[sel]
        xq = x[q]
        xs = occ.xs[k]
        is_member = occ.member[k, q]
        # A member finds itself at x == xq: skip it by searching strictly to the right.
        pos_f = np.where(
            is_member, np.searchsorted(xs, xq, side="right"), np.searchsorted(xs, xq, side="left")
        )
        pos_r = np.searchsorted(xs, xq, side="left") - 1
        ok_f = pos_f < xs.size
        ok_r = pos_r >= 0
        front[sel[ok_f]] = occ.order[k][pos_f[ok_f]]
        rear[sel[ok_r]] = occ.order[k][pos_r[ok_r]]
    return front, rear
