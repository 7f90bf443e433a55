"""Human drivers: car following, lane changes and the steering cascade.

All functions work on whole arrays of vehicles.  The formulas are highway-env's
``IDMVehicle.act`` / ``change_lane_policy`` / ``mobil`` / ``steering_control`` so that
grdf's traffic can be cross-checked against that simulator (tests/sim), with these
extensions (each one a field of :class:`~grdf.sim.config.DriverModel`, all off in
``DriverModel.highway_env()``):

- lanes, neighbours and gaps are judged at the body centre, as in highway-env (grdf's
  reference point is the rear axle);
- **braking limit**: every command is clipped at the physical limit b_max (about
  9 m/s^2, emergency braking on a dry road) instead of highway-env's 6 m/s^2, while IDM's
  comfortable b stays each driver's own (Treiber & Kesting, *Traffic Flow Dynamics*,
  ch. 11: b is the comfortable, not the maximum deceleration);
- **ACC model** (Kesting, Treiber & Helbing 2010): IDM blended with the
  constant-acceleration heuristic, so a follower does not brake at the limit for a car
  that cuts in at a short gap but at its own speed;
- **blinker**: a car committed to a lane change counts in its target lane at once, so
  the follower there starts yielding (brakes for it) from that moment, as SUMO's LC2013
  informs the follower a lane changer needs (``informFollower``); highway-env's follower
  reacts only once the changer is within 1 m of its lane;
- **gap acceptance** on predicted positions: a lane change needs a bumper gap to both
  new neighbours, and each of them (and the changer) must be able to stop closing in
  before that gap is used up, braking no harder than b_max (MOBIL's b_safe judges
  comfort, this judges physics);
- **forced lane changes** (Hidas 2005): aggressive drivers held in congestion go when
  the new follower, braking at most ``forced_decel`` from the moment they signal, keeps
  ``forced_gap`` behind them.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from grdf import libm
from grdf.sim.config import DriverModel, RoadConfig
from grdf.sim.idm import (
    IDMParams,
    acc_blend,
    cah_acceleration,
    clamp,
    desired_gap,
    idm_acceleration,
)
from grdf.sim.neighbours import (
    NONE,
    LaneOccupancy,
    lane_occupancy,
    neighbours_in_lane,
    occupancy_arrays,
    on_lane,
)
from grdf.sim.road import Road
from grdf.sim.state import VehicleArrays

ACC_MAX = 6.0  # [m/s^2] highway-env IDMVehicle.ACC_MAX (clip of positive commands)
KP_LATERAL = 1.0 / 0.6  # [1/s] highway-env ControlledVehicle.KP_LATERAL
KP_HEADING = 1.0 / 0.2  # [1/s] highway-env ControlledVehicle.KP_HEADING
MAX_STEERING_ANGLE = np.pi / 3  # [rad] highway-env
RAMP_OBSTACLE_LENGTH = 2.0  # [m] highway-env RoadObject.LENGTH of the merge obstacle
HIGHWAY_ENV = DriverModel.highway_env()


class Centres(NamedTuple):
    """Body centres of every slot [m] (the reference point is the rear axle)."""

    x: np.ndarray
    y: np.ndarray


def centres_of(v: VehicleArrays) -> Centres:
    """Body centres of every slot (as :func:`grdf.sim.collision.body_centres`)."""
    off = 0.5 * v.length - v.rear_overhang
    return Centres(v.x + off * np.cos(v.heading), v.y + off * np.sin(v.heading))


def vehicle_lanes(v: VehicleArrays, road: Road, c: Centres | None = None) -> np.ndarray:
    """Lane index of every slot, judged at the body centre as highway-env does."""
    c = centres_of(v) if c is None else c
    return road.closest_lane(c.x, c.y)


def occupancy(v: VehicleArrays, road: Road, c: Centres, group: np.ndarray | None = None,
              model: DriverModel | None = None, changing: np.ndarray | None = None
              ) -> LaneOccupancy:
    """Lane memberships of every slot, sorted for neighbour queries.

    A car is on a lane when its body centre is within half a lane width + 1 m of the
    lane's centre line (highway-env's ``on_lane(margin=1)``); with ``model.blinker`` a car
    whose target lane is another also counts on its target lane from the moment it
    commits to the change (``changing``: those slots, if already known).  ``model`` None:
    highway-env's rules.
    """
    model = model or HIGHWAY_ENV
    extra = None
    if model.blinker:
        if changing is None:
            changing = np.flatnonzero(v.active & (v.target_lane != v.lane))
        tgt = v.target_lane[changing]
        keep = (tgt >= 0) & (tgt < road.n_lanes)
        extra = (tgt[keep], changing[keep])
    return lane_occupancy(c.x, c.y, v.active, road.lane_y, road.lane_width, road.lane_x_min,
                          road.lane_x_max, group=group, extra=extra)


def lane_members(v: VehicleArrays, road: Road, lane: int, model: DriverModel,
                 c: Centres | None = None) -> np.ndarray:
    """Active vehicles that count on ``lane`` by the rules of :func:`occupancy`
    (``c``: the body centres when known, else computed)."""
    c = centres_of(v) if c is None else c
    m = v.active & on_lane(c.y, road.lane_width * lane, road.lane_width)
    if model.blinker:
        m |= v.active & (v.target_lane == lane)
    return m


def bumper_gap(v: VehicleArrays, c: Centres, rear: np.ndarray, front: np.ndarray) -> np.ndarray:
    """Bumper gap [m] from ``rear``'s front to ``front``'s rear along the road (centre
    distance minus half of each length)."""
    return c.x[front] - c.x[rear] - 0.5 * (v.length[front] + v.length[rear])


def pair_acceleration(
    v: VehicleArrays, c: Centres, ego: np.ndarray, front: np.ndarray, params: IDMParams
) -> np.ndarray:
    """IDM acceleration of vehicles ``ego`` behind ``front`` judged with ``params``.

    Mirrors ``IDMVehicle.acceleration(ego_vehicle, front_vehicle)`` where the *calling*
    vehicle's constants are ``params``: 0 where ego is NONE, free road where front is NONE.
    ``ego`` and ``front`` may be (k, n) stacks of queries with ``params`` of shape (n,).
    """
    return pair_terms(v, c, ego, front, params)[0]


def pair_terms(
    v: VehicleArrays, c: Centres, ego: np.ndarray, front: np.ndarray, params: IDMParams
) -> tuple[np.ndarray, np.ndarray]:
    """(:func:`pair_acceleration`, the pairs' bumper gaps; garbage where either is NONE):
    one compiled loop (:func:`grdf.sim.driving_kernel.pair_loop`) when numba is there,
    the same doubles as :func:`pair_terms_numpy`."""
    from grdf import jit

    ego, front = np.asarray(ego), np.asarray(front)
    n = ego.shape[-1] if ego.ndim else 0
    if not (jit.JIT and ego.ndim in (1, 2) and front.shape == ego.shape and ego.size
            and all(np.ndim(f) == 0 or np.shape(f) == (n,) for f in params)):
        return pair_terms_numpy(v, c, ego, front, params)
    from grdf.sim.driving_kernel import pair_loop

    p = np.empty((6, n))
    for row, field in enumerate(params):
        p[row] = field
    acc, gap = pair_loop(ego.reshape(-1, n).astype(np.int64, copy=False),
                         front.reshape(-1, n).astype(np.int64, copy=False),
                         (v.speed, v.heading, v.target_speed, c.x, v.length), p)
    return acc.reshape(ego.shape), gap.reshape(ego.shape)


def pair_terms_numpy(
    v: VehicleArrays, c: Centres, ego: np.ndarray, front: np.ndarray, params: IDMParams
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pair_terms` in NumPy steps (its reference)."""
    e = np.maximum(ego, 0)
    f = np.maximum(front, 0)
    dv = v.speed[e] - v.speed[f] * np.cos(v.heading[f] - v.heading[e])
    gap = bumper_gap(v, c, e, f)
    acc = idm_acceleration(v.speed[e], v.target_speed[e], gap, dv, front != NONE, params)
    return np.where(ego != NONE, acc, 0.0), gap


def ramp_obstacle_acceleration(
    v: VehicleArrays, c: Centres, idx: np.ndarray, merge_end: float, params: IDMParams
) -> np.ndarray:
    """IDM acceleration towards the stationary obstacle (centred on the merge zone's end)
    that closes the ramp lane (one compiled loop when numba is there,
    :func:`grdf.sim.driving_kernel.ramp_loop`, the same doubles)."""
    from grdf import jit

    idx = np.asarray(idx)
    n = idx.size
    if jit.JIT and idx.ndim == 1 and all(np.ndim(f) == 0 or np.shape(f) == (n,)
                                         for f in params):
        from grdf.sim.driving_kernel import ramp_loop

        p = np.empty((6, n))
        for row, field in enumerate(params):
            p[row] = field
        return ramp_loop(idx.astype(np.int64, copy=False),
                         (c.x, v.length, v.speed, v.target_speed), p, float(merge_end),
                         RAMP_OBSTACLE_LENGTH)
    gap = merge_end - c.x[idx] - 0.5 * (v.length[idx] + RAMP_OBSTACLE_LENGTH)
    return idm_acceleration(v.speed[idx], v.target_speed[idx], gap, v.speed[idx],
                            np.ones(idx.shape, dtype=bool), params)


class DriverTable(NamedTuple):
    """Neighbours and the nine IDM accelerations MOBIL needs, for every vehicle slot.

    ``front``/``rear`` are (3, C): rows current lane, left lane, right lane.  ``acc`` is
    (9, C), all judged with the *slot's own* IDM constants (highway-env's MOBIL uses the
    deciding vehicle's constants): rows self_a, old_following_a, old_following_pred_a,
    then for left and right new_following_a, new_following_pred_a, self_pred_a.
    ``self_a`` is also the slot's IDM on its own lane, ``self_pred_a`` its IDM on the
    side lane, which is what a vehicle changing lane brakes for.  ``gap`` (9, C) holds
    the bumper gap of each of those pairs (meaningless where a party is missing).
    """

    front: np.ndarray
    rear: np.ndarray
    acc: np.ndarray
    gap: np.ndarray


def driver_table(v: VehicleArrays, occ: LaneOccupancy, c: Centres,
                 idx: np.ndarray | None = None) -> DriverTable:
    """One neighbour query (3 lanes per vehicle) and one batched IDM evaluation (one
    compiled loop, :func:`grdf.sim.driving_kernel.table_loop`, when numba is there: the
    same table as :func:`driver_table_numpy`)."""
    from grdf import jit

    if not jit.JIT:
        return driver_table_numpy(v, occ, c, idx)
    from grdf.sim.driving_kernel import table_loop

    me = np.arange(v.capacity) if idx is None else np.asarray(idx, dtype=np.int64)
    state, p = _slot_arrays(v, c)
    return DriverTable(*table_loop(occupancy_arrays(occ), me,
                                   v.lane[me].astype(np.int64, copy=False), state, p))


SlotState = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _slot_arrays(v: VehicleArrays, c: Centres) -> tuple[SlotState, np.ndarray]:
    """The slots' speed, heading, target speed, body-centre x and length, and their IDM
    constants (6, capacity), as the compiled loops take them."""
    return ((v.speed, v.heading, v.target_speed, c.x, v.length),
            np.array(v.idm(), dtype=float).reshape(6, -1))


def driver_table_numpy(v: VehicleArrays, occ: LaneOccupancy, c: Centres,
                       idx: np.ndarray | None = None) -> DriverTable:
    """:func:`driver_table` in NumPy steps (its reference)."""
    me = np.arange(v.capacity) if idx is None else idx
    sel: np.ndarray | slice = slice(None) if idx is None else idx
    lane = v.lane[sel]
    n = me.size
    q_lane = np.concatenate([lane, lane - 1, lane + 1])
    front, rear = neighbours_in_lane(occ, q_lane, np.concatenate([me, me, me]), c.x)
    front, rear = front.reshape(3, n), rear.reshape(3, n)
    cf, cr = front[0], rear[0]
    egos = np.concatenate([me, cr, cr, rear[1], rear[1], me, rear[2], rear[2], me]).reshape(9, n)
    fronts = np.concatenate([cf, me, cf, front[1], me, front[1], front[2], me, front[2]]).reshape(9, n)
    acc, gap = pair_terms(v, c, egos, fronts, v.idm(sel))
    return DriverTable(front, rear, acc, gap)


class SideGaps(NamedTuple):
    """Bumper gaps to the new leader and from the new follower in the two side lanes,
    (2, n) rows left and right (a huge gap where there is no such neighbour), and the
    squared closing speeds of the follower on the changer and of the changer on the
    leader."""

    front: np.ndarray
    rear: np.ndarray
    dv2_rear: np.ndarray
    dv2_front: np.ndarray


NO_GAP = 1.0e6  # [m] the gap to a neighbour that is not there


def side_gaps(v: VehicleArrays, table: DriverTable, me: np.ndarray) -> SideGaps:
    """The :class:`SideGaps` of the vehicles ``me`` from their driver table."""
    f, r = table.front[1:], table.rear[1:]
    g_front = np.where(f != NONE, table.gap[[5, 8]], NO_GAP)  # rows me -> new leader
    g_rear = np.where(r != NONE, table.gap[[4, 7]], NO_GAP)  # rows new follower -> me
    dv_r = np.maximum(v.speed[np.maximum(r, 0)] - v.speed[me], 0.0)
    dv_f = np.maximum(v.speed[me] - v.speed[np.maximum(f, 0)], 0.0)
    return SideGaps(g_front, g_rear, dv_r * dv_r, dv_f * dv_f)


def gaps_acceptable(gaps: SideGaps, gap_min: np.ndarray | float, b_rear: np.ndarray | float,
                    b_own: np.ndarray | float) -> np.ndarray:
    """Gap acceptance on predicted positions, (2, n) for the two side lanes.

    Both bumper gaps must be at least ``gap_min`` now, and stay so on the predicted
    paths: the new follower, braking at b from the moment the change is signalled while
    the changer keeps its speed, closes in by dv^2 / (2 b), so it needs
    b = dv^2 / (2 (g_rear - gap_min)) <= ``b_rear``; the changer behind its new leader
    likewise needs its own b <= ``b_own``.  (Without a neighbour the gap is NO_GAP, which
    any closing speed below 40 m/s fits.)
    """
    room_r, room_f = gaps.rear - gap_min, gaps.front - gap_min
    return ((room_f >= 0.0) & (room_r >= 0.0) & (gaps.dv2_rear <= 2.0 * b_rear * room_r)
            & (gaps.dv2_front <= 2.0 * b_own * room_f))


def forced_change_ok(v: VehicleArrays, me: np.ndarray, gaps: SideGaps) -> np.ndarray:
    """Forced lane change (Hidas 2005) of the vehicles ``me`` into either side lane, (2, n),
    given their :class:`SideGaps`.

    Only drivers held below ``forced_below`` x their desired speed for ``forced_patience``
    seconds force, and never those with ``forced_decel = 0``.  They go when :func:`gaps_acceptable` holds with
    ``forced_gap`` and the new follower braking at most ``forced_decel`` (the braking
    they are ready to impose), themselves at most their comfortable b.
    """
    stuck = v.held[me] >= v.forced_patience[me]
    return ((v.forced_decel[me] > 0) & stuck
            & gaps_acceptable(gaps, v.forced_gap[me], v.forced_decel[me], -v.comfort_acc_min[me]))


def mobil_from_table(
    v: VehicleArrays, road: Road, table: DriverTable, model: DriverModel,
    me: np.ndarray | None = None,
) -> np.ndarray:
    """MOBIL's new target lane for the vehicles ``me`` (all slots when None) whose
    table columns are given.

    highway-env checks the left then the right side lane and keeps the last that
    passes, so "right" wins when both pass; ramp vehicles (a planned route) need only
    the two safety criteria and may only move left, inside the merge zone.  Drivers
    that force (aggressive ones) replace the new follower's safety test by
    :func:`forced_change_ok` when it fails.  With ``model.gap_acceptance`` every change
    also needs :func:`gaps_acceptable` at the physical limit.  Both sides are judged in
    one (2, n) batch.  One compiled loop (:func:`grdf.sim.driving_kernel.mobil_loop`)
    when numba is there, the same lanes as :func:`mobil_from_table_numpy`.
    """
    from grdf import jit

    if not jit.JIT:
        return mobil_from_table_numpy(v, road, table, model, me)
    from grdf.sim.driving_kernel import mobil_loop

    idx = np.arange(v.capacity) if me is None else np.asarray(me, dtype=np.int64)
    drivers = (v.speed, v.max_braking_imposed, v.forced_decel, v.held, v.forced_patience,
               v.forced_gap, v.comfort_acc_min, v.politeness, v.min_acc_gain)
    parts = (table.acc, table.gap, table.front, table.rear)
    return mobil_loop(idx, v.lane[idx].astype(np.int64, copy=False), v.x, parts, drivers,
                      _mobil_constants(road.config, model))


@functools.lru_cache(maxsize=64)
def _mobil_constants(road: RoadConfig, model: DriverModel) -> np.ndarray:
    """:func:`grdf.sim.driving_kernel.mobil_loop`'s constants, in its order (read-only)."""
    c = np.array([road.lanes_count, float(road.ramp), road.merge_start, road.merge_end,
                  float(model.gap_acceptance), model.min_change_gap, model.emergency_decel],
                 dtype=float)  # fmt: skip
    c.setflags(write=False)
    return c


def mobil_from_table_numpy(
    v: VehicleArrays, road: Road, table: DriverTable, model: DriverModel,
    me: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`mobil_from_table` in NumPy steps (its reference)."""
    sel: np.ndarray | slice = slice(None) if me is None else me
    idx = np.arange(v.capacity) if me is None else me
    lane = v.lane[sel]
    acc = table.acc
    self_a, old_following_a, old_following_pred_a = acc[0], acc[1], acc[2]
    # (2, n) views, rows left and right: new_following_a, new_following_pred_a, self_pred_a
    side = acc[3:9].reshape(2, 3, -1)
    new_following_a, new_following_pred_a, self_pred_a = side[:, 0], side[:, 1], side[:, 2]
    cand = lane + np.array([[-1], [1]])
    allowed = (cand >= 0) & (cand < road.lanes_count)
    on_ramp = None
    if road.has_ramp:
        on_ramp = lane == road.lanes_count
        allowed[0] &= ~on_ramp | road.in_merge_zone(v.x[sel])  # only left, in the zone
        allowed[1] &= ~on_ramp
    b_safe = v.max_braking_imposed[sel]
    # Safety: the new follower must not brake harder than b_safe ...
    safe = new_following_pred_a >= -b_safe
    # only drivers held up for their patience may force
    forcing = ((v.forced_decel[sel] > 0) & (v.held[sel] >= v.forced_patience[sel])).any()
    gaps = side_gaps(v, table, idx) if forcing or model.gap_acceptance else None
    if gaps is not None and forcing:  # ... or, for forcing drivers, be able to make room.
        safe |= forced_change_ok(v, idx, gaps)
    ok = allowed & safe
    if gaps is not None and model.gap_acceptance:
        b_max = model.emergency_decel
        ok &= gaps_acceptable(gaps, model.min_change_gap, b_max, b_max)
    # MOBIL incentive with politeness p.
    gain = self_pred_a - self_a + v.politeness[sel] * (
        new_following_pred_a - new_following_a + old_following_pred_a - old_following_a)
    passed = ok & (gain >= v.min_acc_gain[sel])
    if on_ramp is not None:
        # Route (ramp) vehicles: own braking must be safe too, no incentive needed.
        passed = np.where(on_ramp, ok & (self_pred_a >= -b_safe), passed)
    return np.where(passed[1], cand[1], np.where(passed[0], cand[0], lane))


def mobil_decisions(
    v: VehicleArrays, road: Road, deciders: np.ndarray, model: DriverModel,
    group: np.ndarray | None = None,
) -> np.ndarray:
    """New target lane of each vehicle in ``deciders`` by MOBIL (its own lane if none),
    with the lanes and neighbours the simulator would see now."""
    if deciders.size == 0:
        return v.lane[deciders].copy()
    c = centres_of(v)
    occ = occupancy(v, road, c, group, model)
    return mobil_from_table(v, road, driver_table(v, occ, c, deciders), model, deciders)


def abort_conflicting_changes(
    v: VehicleArrays,
    c: Centres,
    changing: np.ndarray,
    group: np.ndarray | None = None,
    others: np.ndarray | None = None,
) -> np.ndarray:
    """Which of the lane changes of ``changing`` to abort (highway-env's rule).

    A vehicle changing lane aborts when another vehicle of ``others`` (default: the
    same set), not yet in that lane but also changing into it, is ahead of it closer
    than its desired gap.  highway-env counts every controlled vehicle there, so the
    simulator passes all vehicles changing lane, CAVs included.  With ``group`` (the
    road of every slot, for a batch of episodes) only vehicles of one road interact.
    One compiled loop (:func:`grdf.sim.driving_kernel.abort_loop`) when numba is there,
    the same answers as :func:`abort_conflicting_changes_numpy`.
    """
    from grdf import jit

    o = changing if others is None else others
    if not jit.JIT or changing.size == 0 or o.size == 0:
        return abort_conflicting_changes_numpy(v, c, changing, group, others)
    from grdf.sim.driving_kernel import abort_loop

    e = np.asarray(changing, dtype=np.int64)
    p = np.array(v.idm(e), dtype=float).reshape(6, -1)
    roads = np.zeros(0, np.int64) if group is None else np.asarray(group, dtype=np.int64)
    return abort_loop(e, np.asarray(o, dtype=np.int64),
                      (v.lane.astype(np.int64, copy=False),
                       v.target_lane.astype(np.int64, copy=False)),
                      roads, (c.x, v.length, v.speed, v.heading), p)


def abort_conflicting_changes_numpy(
    v: VehicleArrays,
    c: Centres,
    changing: np.ndarray,
    group: np.ndarray | None = None,
    others: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`abort_conflicting_changes` in NumPy steps (its reference)."""
    o = changing if others is None else others
    if changing.size == 0 or o.size == 0:
        return np.zeros(changing.shape, dtype=bool)
    e = changing
    tgt = v.target_lane[e]
    # Pairs (changer, other) with the same target lane; changers are few, so pairwise is cheap.
    same = (tgt[:, None] == v.target_lane[o][None, :]) & (e[:, None] != o[None, :])
    if group is not None:
        same &= group[e][:, None] == group[o][None, :]
    other_not_in = v.lane[o][None, :] != tgt[:, None]
    col = (slice(None), None)  # row vehicle judges the column vehicle ahead of it
    ahead = c.x[o][None, :] > c.x[e][col]
    gap = bumper_gap(v, c, e[col], o[None, :])
    params = IDMParams(*(np.asarray(a)[col] for a in v.idm(e)))
    dv = v.speed[e][col] - v.speed[o][None, :] * np.cos(v.heading[o][None, :] - v.heading[e][col])
    # highway-env: centre distance d < d* with d* = s* + 5 m, i.e. bumper gap < s*.
    return (same & other_not_in & ahead & (gap < desired_gap(v.speed[e][col], dv, params))
            ).any(axis=1)


def _acc_on(v: VehicleArrays, me: np.ndarray, front: np.ndarray, gap: np.ndarray,
            a_idm: np.ndarray, coolness: float) -> np.ndarray:
    """The ACC model's acceleration of ``me`` behind ``front`` (bumper ``gap``) given its
    IDM part; any (k, n) stack of fronts for the n vehicles ``me`` in one batch."""
    f = np.maximum(front, 0)
    a_cah = cah_acceleration(v.speed[me], v.speed[f], v.accel[f], gap, v.comfort_acc_max[me])
    a = acc_blend(a_idm, a_cah, -v.comfort_acc_min[me], coolness)
    return np.where((front != NONE) & (gap > 0.0), a, a_idm)


def idm_from_table(
    v: VehicleArrays, road: Road, table: DriverTable, c: Centres, model: DriverModel,
    me: np.ndarray | None = None,
) -> np.ndarray:
    """Longitudinal command of the vehicles ``me`` (all slots when None): the car
    following on the current lane and, while changing, on the target lane (the smaller);
    the ramp obstacle on the ramp; clipped to [-b_max, ACC_MAX] (highway-env's
    ``IDMVehicle.act`` clips at +-6 m/s^2).  The step uses :func:`idm_commands`, the same
    numbers from only the table entries this reads; this is its reference (tested)."""
    sel: np.ndarray | slice = slice(None) if me is None else me
    idx = np.arange(v.capacity) if me is None else me
    lane, target = v.lane[sel], v.target_lane[sel]
    acc = table.acc
    own, left, right = acc[0], acc[5], acc[8]
    if model.coolness > 0.0:  # the three lanes' car following in one (3, n) batch
        rows = [0, 5, 8]  # self on its own lane, on the left one, on the right one
        own, left, right = _acc_on(v, idx, table.front, table.gap[rows], acc[rows],
                                   model.coolness)
    acc_cmd = np.where(target == lane - 1, np.minimum(own, left), own)
    acc_cmd = np.where(target == lane + 1, np.minimum(acc_cmd, right), acc_cmd)
    if road.has_ramp:
        on_ramp = lane == road.lanes_count
        if on_ramp.any():
            acc_o = ramp_obstacle_acceleration(v, c, idx, road.config.merge_end, v.idm(sel))
            acc_cmd = np.where(on_ramp, np.minimum(acc_cmd, acc_o), acc_cmd)
    return clamp(acc_cmd, -model.emergency_decel, ACC_MAX)


def lane_following(v: VehicleArrays, occ: LaneOccupancy, c: Centres, me: np.ndarray,
                   lane: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leader of each vehicle ``me`` on lane ``lane`` (NONE where there is none), the
    vehicle's IDM acceleration behind it with its own constants and their bumper gap:
    one column of a :class:`DriverTable` (row self_a for the own lane, self_pred_a for a
    side lane).  One compiled loop (:func:`grdf.sim.driving_kernel.follow_loop`) when
    numba is there, the same numbers."""
    from grdf import jit

    if jit.JIT:
        from grdf.sim.driving_kernel import follow_loop

        state, p = _slot_arrays(v, c)
        return follow_loop(occupancy_arrays(occ), np.asarray(me, dtype=np.int64),
                           np.asarray(lane, dtype=np.int64), state, p)
    front, _ = neighbours_in_lane(occ, lane, me, c.x)
    acc, gap = pair_terms(v, c, me, front, v.idm(me))
    return front, acc, gap


def idm_commands(
    v: VehicleArrays, road: Road, occ: LaneOccupancy, c: Centres, model: DriverModel,
    me: np.ndarray,
) -> np.ndarray:
    """:func:`idm_from_table` of the vehicles ``me`` on the table
    ``driver_table(v, occ, c, me)``, computing only the pairs it reads: every vehicle
    behind its leader in its own lane, and those changing into a neighbouring lane also
    behind their leader there (the same numbers, pair by pair)."""
    lane, target = v.lane[me], v.target_lane[me]
    n = me.size
    side = np.flatnonzero(np.abs(target - lane) == 1)  # rows left / right of the table
    # one batch: every vehicle on its own lane, then the changers on their target lane
    q = np.concatenate([me, me[side]])
    front, acc, gap = lane_following(v, occ, c, q, np.concatenate([lane, target[side]]))
    if model.coolness > 0.0:
        acc = _acc_on(v, q, front, gap, acc, model.coolness)
    acc_cmd = acc[:n].copy()
    acc_cmd[side] = np.minimum(acc_cmd[side], acc[n:])
    if road.has_ramp:
        ramp = np.flatnonzero(lane == road.lanes_count)
        if ramp.size:
            r = me[ramp]
            acc_o = ramp_obstacle_acceleration(v, c, r, road.config.merge_end, v.idm(r))
            acc_cmd[ramp] = np.minimum(acc_cmd[ramp], acc_o)
    return clamp(acc_cmd, -model.emergency_decel, ACC_MAX)


def steering_cascade(
    y: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    y_target: np.ndarray,
    wheelbase: np.ndarray,
    max_steering: float | np.ndarray = MAX_STEERING_ANGLE,
    dt: float = 0.0,
    max_heading: float = np.pi / 4,
) -> np.ndarray:
    """highway-env's steering cascade onto a straight lane centre, for a rear-axle bicycle.

    lateral position -> lateral speed command -> heading reference -> heading-rate
    command -> front-wheel angle delta = atan(wheelbase * psi_dot / v); the heading
    reference is limited to +-``max_heading`` (highway-env: pi/4).

    With a step ``dt`` > 0 the gains are capped for the explicit Euler update: the
    heading-rate gain at 1 / dt (the heading then reaches its reference in one step and
    never overshoots it) and the lateral gain at 0.5 / dt (the lateral loop, one step
    behind the heading, then has poles of modulus 0.71).  At highway-env's 15 Hz both
    caps (15 /s, 7.5 /s) are above KP_HEADING = 5 /s and KP_LATERAL = 1.67 /s and change
    nothing; at 2 Hz the uncapped loops diverge (heading up to 2.4 rad).  One compiled
    loop (:func:`grdf.sim.driving_kernel.steering_loop`) for 1-D inputs when numba is
    there, the same doubles as :func:`steering_cascade_numpy`.
    """
    from grdf import jit

    cols = [np.asarray(a) for a in (y, heading, speed, y_target, wheelbase)]
    lim = np.asarray(max_steering, dtype=float).reshape(-1)
    n = cols[0].size
    if not (jit.JIT and all(a.ndim == 1 and a.size == n and a.dtype == np.float64
                            for a in cols) and lim.size in (1, n)):
        return steering_cascade_numpy(y, heading, speed, y_target, wheelbase, max_steering,
                                      dt, max_heading)
    from grdf.sim.driving_kernel import steering_loop

    gains = (KP_LATERAL if dt <= 0.0 else min(KP_LATERAL, 0.5 / dt),
             KP_HEADING if dt <= 0.0 else min(KP_HEADING, 1.0 / dt))
    return steering_loop((cols[0], cols[1], cols[2], cols[3], cols[4]), lim, gains,
                         float(max_heading))


def steering_cascade_numpy(
    y: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    y_target: np.ndarray,
    wheelbase: np.ndarray,
    max_steering: float | np.ndarray = MAX_STEERING_ANGLE,
    dt: float = 0.0,
    max_heading: float = np.pi / 4,
) -> np.ndarray:
    """:func:`steering_cascade` in NumPy steps (its reference)."""
    v_nz = np.where(np.abs(speed) > 1e-2, speed, np.where(speed >= 0, 1e-2, -1e-2))
    kp_lat = KP_LATERAL if dt <= 0.0 else min(KP_LATERAL, 0.5 / dt)
    lateral_speed_command = -kp_lat * (y - y_target)
    heading_command = libm.arcsin(clamp(lateral_speed_command / v_nz, -1.0, 1.0))
    heading_ref = clamp(heading_command, -max_heading, max_heading)
    err = (heading_ref - heading + np.pi) % (2 * np.pi) - np.pi
    kp = KP_HEADING if dt <= 0.0 else min(KP_HEADING, 1.0 / dt)
    heading_rate_command = kp * err
    steering = libm.arctan(wheelbase * heading_rate_command / v_nz)
    return clamp(steering, -max_steering, max_steering)
