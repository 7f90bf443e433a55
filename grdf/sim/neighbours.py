"""Leader and follower of every vehicle in any lane, by sorting (no all-pairs scan).

A vehicle is *on* a lane when its reference point is within half a lane width plus
``margin`` of the lane's centre line (highway-env's ``on_lane(margin=1)``), so a car in
the middle of a lane change counts in both lanes, as in highway-env.

All (lane, vehicle) memberships are sorted once by the composite key
``lane * LANE_KEY + x``; a query for any lane is then one ``searchsorted`` over all lanes.
Several independent roads (episodes of a batch) share one sort when every vehicle
carries a ``group``: their lanes are numbered apart, ``group * n_lanes + lane``, so
no query ever finds a vehicle of another group.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

NONE = -1  # index meaning "no vehicle"
ON_LANE_MARGIN = 1.0  # [m] highway-env on_lane(margin=1)


def on_lane(y: np.ndarray, lane_centre: np.ndarray | float, lane_width: float,
            margin: np.ndarray | float = ON_LANE_MARGIN) -> np.ndarray:
    """Whether reference points ``y`` count on lanes centred at ``lane_centre`` (broadcast):
    within half a lane width plus ``margin`` of the centre line."""
    return np.abs(y - lane_centre) <= 0.5 * lane_width + margin
LANE_KEY = 1.0e7  # [m] separates lanes in the composite sort key (|x| must stay below 5e6 m)


class LaneOccupancy(NamedTuple):
    """Sorted (lane, x) memberships of the vehicles."""

    keys: np.ndarray  # sorted composite keys lane * LANE_KEY + x
    vehicle: np.ndarray  # vehicle index of each key
    lane: np.ndarray  # lane of each key (group * n_lanes + lane with groups)
    member: np.ndarray  # (lanes, N) bool: vehicle is on lane
    group: np.ndarray | None = None  # (N,) road of each vehicle, None for one road


def lane_occupancy(
    x: np.ndarray,
    y: np.ndarray,
    active: np.ndarray,
    lane_y: np.ndarray,
    lane_width: float,
    lane_x_min: np.ndarray,
    lane_x_max: np.ndarray,
    margin: np.ndarray | float = ON_LANE_MARGIN,
    group: np.ndarray | None = None,
    extra: tuple[np.ndarray, np.ndarray] | None = None,
) -> LaneOccupancy:
    """Sort every (lane, vehicle) membership by lane, then x (one ``argsort``).

    ``margin``: [m] beyond the half lane width, one for all or one per vehicle.
    ``group``: the road (batch episode) of each vehicle, None when all share one road.
    ``extra``: (lanes, vehicles) memberships to add (e.g. signalled lane changes).
    The memberships come from one compiled loop
    (:func:`grdf.sim.driving_kernel.membership_loop`) when numba is there, the same
    arrays as :func:`lane_occupancy_numpy`; the sort is NumPy's in both.
    """
    from grdf import jit

    m = np.asarray(margin, dtype=float).reshape(-1)
    args = (x, y, active, lane_y, lane_x_min, lane_x_max)
    if not (jit.JIT and all(np.ndim(a) == 1 for a in args) and m.size in (1, x.size)):
        return lane_occupancy_numpy(x, y, active, lane_y, lane_width, lane_x_min, lane_x_max,
                                    margin, group, extra)
    from grdf.sim.driving_kernel import membership_loop

    no = np.zeros(0, np.int64)
    ex = (no, no) if extra is None else (np.asarray(extra[0], dtype=np.int64),
                                         np.asarray(extra[1], dtype=np.int64))
    roads = no if group is None else np.asarray(group, dtype=np.int64)
    member, lane, veh, keys = membership_loop(
        (np.asarray(lane_y, dtype=float), np.asarray(lane_x_min, dtype=float),
         np.asarray(lane_x_max, dtype=float), float(lane_width)),
        (np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(active, dtype=bool)),
        m, roads, ex)
    order = np.argsort(keys, kind="stable")
    return LaneOccupancy(keys[order], veh[order], lane[order], member, group)


def lane_occupancy_numpy(
    x: np.ndarray,
    y: np.ndarray,
    active: np.ndarray,
    lane_y: np.ndarray,
    lane_width: float,
    lane_x_min: np.ndarray,
    lane_x_max: np.ndarray,
    margin: np.ndarray | float = ON_LANE_MARGIN,
    group: np.ndarray | None = None,
    extra: tuple[np.ndarray, np.ndarray] | None = None,
) -> LaneOccupancy:
    """:func:`lane_occupancy` in NumPy steps (its reference)."""
    m = np.asarray(margin)
    member = (
        active[None, :]
        & on_lane(y[None, :], lane_y[:, None], lane_width, m[None, :] if m.ndim else m)
        & (x[None, :] >= lane_x_min[:, None])
        & (x[None, :] <= lane_x_max[:, None])
    )
    if extra is not None and extra[1].size:
        member[extra[0], extra[1]] = True
    lane, veh = np.nonzero(member)
    if group is not None:
        lane = group[veh] * lane_y.size + lane
    keys = lane * LANE_KEY + x[veh]
    order = np.argsort(keys, kind="stable")
    return LaneOccupancy(keys[order], veh[order], lane[order], member, group)


def neighbours_in_lane(
    occ: LaneOccupancy, lane: np.ndarray, query: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Front and rear vehicle of each ``query`` vehicle on lane ``lane[k]``.

    Front: the nearest other vehicle with x >= x_query; rear: nearest with x < x_query
    (highway-env's ``Road.neighbour_vehicles`` rule).  ``NONE`` where there is none or
    the lane index is out of range (e.g. -1).  One compiled loop
    (:func:`grdf.sim.driving_kernel.neighbours_loop`) when numba is there, the same
    answers as :func:`neighbours_in_lane_numpy`.
    """
    from grdf import jit

    lane, query = np.asarray(lane), np.asarray(query)
    if not (jit.JIT and lane.ndim == 1 and query.shape == lane.shape):
        return neighbours_in_lane_numpy(occ, lane, query, x)
    from grdf.sim.driving_kernel import neighbours_loop

    return neighbours_loop(occupancy_arrays(occ), lane.astype(np.int64, copy=False),
                           query.astype(np.int64, copy=False), np.asarray(x, dtype=float))


def occupancy_arrays(occ: LaneOccupancy
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The occupancy as the compiled loops take it: keys, vehicles and key lanes (int64),
    membership, and the vehicles' roads (empty for one road)."""
    group = np.zeros(0, np.int64) if occ.group is None else occ.group.astype(np.int64, copy=False)
    return (occ.keys, occ.vehicle.astype(np.int64, copy=False),
            occ.lane.astype(np.int64, copy=False), occ.member, group)


def neighbours_in_lane_numpy(
    occ: LaneOccupancy, lane: np.ndarray, query: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`neighbours_in_lane` in NumPy steps (its reference)."""
    n_lanes = occ.member.shape[0]
    valid = (lane >= 0) & (lane < n_lanes)
    ln = np.where(valid, lane, 0)
    is_member = valid & occ.member[ln, query]
    if occ.group is not None:
        ln = occ.group[query] * n_lanes + ln
    qkey = ln * LANE_KEY + x[query]
    # A member finds its own key: skip it by searching strictly to the right.
    left = np.searchsorted(occ.keys, qkey, side="left")
    right = np.searchsorted(occ.keys, qkey, side="right")
    pos_f = np.where(is_member, right, left)
    pos_r = left - 1
    m = occ.keys.size
    if m == 0:
        none = np.full(query.shape, NONE, dtype=np.int64)
        return none, none.copy()
    pf = np.minimum(pos_f, m - 1)
    pr = np.maximum(pos_r, 0)
    ok_f = valid & (pos_f < m) & (occ.lane[pf] == ln)
    ok_r = valid & (pos_r >= 0) & (occ.lane[pr] == ln)
    front = np.where(ok_f, occ.vehicle[pf], NONE)
    rear = np.where(ok_r, occ.vehicle[pr], NONE)
    return front.astype(np.int64), rear.astype(np.int64)
