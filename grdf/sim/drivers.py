"""Human drivers: IDM acceleration, MOBIL lane changes and the steering cascade.

All functions work on whole arrays of vehicles.  They follow highway-env's
``IDMVehicle.act`` / ``change_lane_policy`` / ``mobil`` / ``steering_control`` so that
grdf's traffic can be cross-checked against that simulator (tests/sim).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grdf.sim.idm import IDMParams, clamp, desired_gap, idm_acceleration
from grdf.sim.neighbours import NONE, LaneOccupancy, neighbours_in_lane
from grdf.sim.road import Road
from grdf.sim.state import VehicleArrays

ACC_MAX = 6.0  # [m/s^2] highway-env IDMVehicle.ACC_MAX (command clip)
KP_LATERAL = 1.0 / 0.6  # [1/s] highway-env ControlledVehicle.KP_LATERAL
KP_HEADING = 1.0 / 0.2  # [1/s] highway-env ControlledVehicle.KP_HEADING
MAX_STEERING_ANGLE = np.pi / 3  # [rad] highway-env
RAMP_OBSTACLE_LENGTH = 2.0  # [m] highway-env RoadObject.LENGTH of the merge obstacle


def pair_acceleration(
    v: VehicleArrays, ego: np.ndarray, front: np.ndarray, params: IDMParams
) -> np.ndarray:
    """IDM acceleration of vehicles ``ego`` behind ``front`` judged with ``params``.

    Mirrors ``IDMVehicle.acceleration(ego_vehicle, front_vehicle)`` where the *calling*
    vehicle's constants are ``params``: 0 where ego is NONE, free road where front is NONE.
    ``ego`` and ``front`` may be (k, n) stacks of queries with ``params`` of shape (n,).
    """
    has_ego = ego != NONE
    has_front = front != NONE
    e = np.maximum(ego, 0)
    f = np.maximum(front, 0)
    dv = v.speed[e] - v.speed[f] * np.cos(v.heading[f] - v.heading[e])
    acc = idm_acceleration(
        v.speed[e], v.target_speed[e], v.x[f] - v.x[e], dv, has_front,
        v.length[e], v.length[f], params,
    )
    return np.where(has_ego, acc, 0.0)


def ramp_obstacle_acceleration(
    v: VehicleArrays, idx: np.ndarray, merge_end: float, params: IDMParams
) -> np.ndarray:
    """IDM acceleration towards the stationary obstacle that closes the ramp lane."""
    return idm_acceleration(
        v.speed[idx], v.target_speed[idx], merge_end - v.x[idx], v.speed[idx],
        np.ones(idx.shape, dtype=bool), v.length[idx], np.full(idx.shape, RAMP_OBSTACLE_LENGTH),
        params,
    )


class DriverTable(NamedTuple):
    """Neighbours and the nine IDM accelerations MOBIL needs, for every vehicle slot.

    ``front``/``rear`` are (3, C): rows current lane, left lane, right lane.  ``acc`` is
    (9, C), all judged with the *slot's own* IDM constants (highway-env's MOBIL uses the
    deciding vehicle's constants): rows self_a, old_following_a, old_following_pred_a,
    then for left and right new_following_a, new_following_pred_a, self_pred_a.
    ``self_a`` is also the slot's IDM on its own lane, ``self_pred_a`` its IDM on the
    side lane, which is what a vehicle changing lane brakes for.
    """

    front: np.ndarray
    rear: np.ndarray
    acc: np.ndarray


def driver_table(v: VehicleArrays, occ: LaneOccupancy, idx: np.ndarray | None = None) -> DriverTable:
    """One neighbour query (3 lanes per vehicle) and one batched IDM evaluation."""
    me = np.arange(v.capacity) if idx is None else idx
    lane = v.lane[me]
    n = me.size
    q_lane = np.concatenate([lane, lane - 1, lane + 1])
    front, rear = neighbours_in_lane(occ, q_lane, np.concatenate([me, me, me]), v.x)
    front, rear = front.reshape(3, n), rear.reshape(3, n)
    cf, cr = front[0], rear[0]
    egos = np.concatenate([me, cr, cr, rear[1], rear[1], me, rear[2], rear[2], me]).reshape(9, n)
    fronts = np.concatenate([cf, me, cf, front[1], me, front[1], front[2], me, front[2]]).reshape(9, n)
    acc = pair_acceleration(v, egos, fronts, v.idm(me))
    return DriverTable(front, rear, acc)


def forced_change_ok(
    v: VehicleArrays, me: np.ndarray, new_front: np.ndarray, new_rear: np.ndarray
) -> np.ndarray:
    """Forced lane change (Hidas 2005) of the vehicles ``me`` into the lane whose
    neighbours are ``new_front`` / ``new_rear``.

    The front must be clear by ``forced_gap`` (bumper to bumper); the new follower must
    be able to open a ``forced_gap`` behind the vehicle within ``forced_time`` by braking
    at b_req = 2 (forced_gap - g_rear + dv T) / T^2 <= ``forced_decel``, where dv is its
    closing speed; and the driver must keep forced_gap to its new leader braking no
    harder than its own comfortable deceleration b.  Only drivers held below ``forced_below`` x their desired speed
    force; drivers with ``forced_decel = 0`` never do.
    """
    gap_min, T = v.forced_gap[me], v.forced_time[me]
    f, r = np.maximum(new_front, 0), np.maximum(new_rear, 0)
    x_me = v.x[me] - v.rear_overhang[me]
    g_front = np.where(new_front != NONE, (v.x[f] - v.rear_overhang[f]) - (x_me + v.length[me]),
                       np.inf)
    g_rear = np.where(new_rear != NONE, x_me - (v.x[r] - v.rear_overhang[r] + v.length[r]), np.inf)
    dv = np.where(new_rear != NONE, v.speed[r] - v.speed[me], 0.0)
    b_req = np.maximum(2.0 * (gap_min - g_rear + dv * T) / (T * T), 0.0)
    # ... and the driver itself must be able to keep forced_gap to its new leader.
    dv_f = np.where(new_front != NONE, v.speed[me] - v.speed[f], 0.0)
    b_own = np.maximum(2.0 * (gap_min - g_front + dv_f * T) / (T * T), 0.0)
    stuck = v.speed[me] < v.forced_below[me] * v.target_speed[me]
    return ((v.forced_decel[me] > 0) & stuck & (g_front >= gap_min)
            & (g_rear > -0.5 * v.length[me]) & (b_req <= v.forced_decel[me])
            & (b_own <= -v.comfort_acc_min[me]))


def mobil_from_table(
    v: VehicleArrays, road: Road, table: DriverTable, me: np.ndarray | None = None
) -> np.ndarray:
    """MOBIL's new target lane for the vehicles ``me`` (all slots when None) whose
    table columns are given.

    highway-env checks the left then the right side lane and keeps the last that
    passes, so "right" wins when both pass; ramp vehicles (a planned route) need only
    the two safety criteria and may only move left, inside the merge zone.  Drivers
    that force (aggressive ones) replace the new follower's safety test by
    :func:`forced_change_ok` when it fails.  Both sides are judged in one (2, n) batch.
    """
    sel: np.ndarray | slice = slice(None) if me is None else me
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
    if (v.forced_decel[sel] > 0).any():  # ... or, for forcing drivers, be able to make room.
        idx = np.arange(v.capacity) if me is None else me
        safe |= forced_change_ok(v, idx, table.front[1:], table.rear[1:])
    ok = allowed & safe
    # MOBIL incentive with politeness p.
    gain = self_pred_a - self_a + v.politeness[sel] * (
        new_following_pred_a - new_following_a + old_following_pred_a - old_following_a)
    passed = ok & (gain >= v.min_acc_gain[sel])
    if on_ramp is not None:
        # Route (ramp) vehicles: own braking must be safe too, no incentive needed.
        passed = np.where(on_ramp, ok & (self_pred_a >= -b_safe), passed)
    return np.where(passed[1], cand[1], np.where(passed[0], cand[0], lane))


def mobil_decisions(
    v: VehicleArrays, road: Road, occ: LaneOccupancy, deciders: np.ndarray
) -> np.ndarray:
    """New target lane of each vehicle in ``deciders`` by MOBIL (its own lane if none)."""
    if deciders.size == 0:
        return v.lane[deciders].copy()
    return mobil_from_table(v, road, driver_table(v, occ, deciders), deciders)


def abort_conflicting_changes(
    v: VehicleArrays,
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
    """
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
    d = v.x[o][None, :] - v.x[e][:, None]
    col = (slice(None), None)  # row vehicle judges the column vehicle ahead of it
    params = IDMParams(*(a[col] for a in v.idm(e)))
    dv = v.speed[e][col] - v.speed[o][None, :] * np.cos(v.heading[o][None, :] - v.heading[e][col])
    d_star = desired_gap(v.speed[e][col], dv, v.length[e][col], v.length[o][None, :], params)
    return (same & other_not_in & (d > 0) & (d < d_star)).any(axis=1)
    tgt = v.target_lane[changing]
    # Pairs among changers with the same target lane; changers are few, so pairwise is cheap.
    same = (tgt[:, None] == tgt[None, :]) & ~np.eye(changing.size, dtype=bool)
    if group is not None:
        g = group[changing]
        same &= g[:, None] == g[None, :]
    other_not_in = v.lane[changing][None, :] != tgt[:, None]
    d = v.x[changing][None, :] - v.x[changing][:, None]
    e = changing
    col = (slice(None), None)  # row vehicle judges the column vehicle ahead of it
    params = IDMParams(*(a[col] for a in v.idm(e)))
    dv = v.speed[e][col] - v.speed[e][None, :] * np.cos(v.heading[e][None, :] - v.heading[e][col])
    d_star = desired_gap(v.speed[e][col], dv, v.length[e][col], v.length[e][None, :], params)
    abort = (same & other_not_in & (d > 0) & (d < d_star)).any(axis=1)
    return abort


def idm_from_table(
    v: VehicleArrays, road: Road, table: DriverTable, me: np.ndarray | None = None
) -> np.ndarray:
    """Longitudinal command of the vehicles ``me`` (all slots when None): IDM on the
    current lane and, while changing, on the target lane (the smaller); the ramp
    obstacle on the ramp; clipped to ACC_MAX (highway-env's ``IDMVehicle.act``)."""
    sel: np.ndarray | slice = slice(None) if me is None else me
    lane, target = v.lane[sel], v.target_lane[sel]
    acc = table.acc
    acc_cmd = np.where(target == lane - 1, np.minimum(acc[0], acc[5]), acc[0])
    acc_cmd = np.where(target == lane + 1, np.minimum(acc_cmd, acc[8]), acc_cmd)
    if road.has_ramp:
        on_ramp = lane == road.lanes_count
        if on_ramp.any():
            idx = np.arange(v.capacity) if me is None else me
            acc_o = ramp_obstacle_acceleration(v, idx, road.config.merge_end, v.idm(sel))
            acc_cmd = np.where(on_ramp, np.minimum(acc_cmd, acc_o), acc_cmd)
    return clamp(acc_cmd, -ACC_MAX, ACC_MAX)


def steering_cascade(
    y: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    y_target: np.ndarray,
    wheelbase: np.ndarray,
    max_steering: float | np.ndarray = MAX_STEERING_ANGLE,
) -> np.ndarray:
    """highway-env's steering cascade onto a straight lane centre, for a rear-axle bicycle.

    lateral position -> lateral speed command -> heading reference -> heading-rate
    command -> front-wheel angle delta = atan(wheelbase * psi_dot / v).
    """
    v_nz = np.where(np.abs(speed) > 1e-2, speed, np.where(speed >= 0, 1e-2, -1e-2))
    lateral_speed_command = -KP_LATERAL * (y - y_target)
    heading_command = np.arcsin(clamp(lateral_speed_command / v_nz, -1.0, 1.0))
    heading_ref = clamp(heading_command, -np.pi / 4, np.pi / 4)
    err = (heading_ref - heading + np.pi) % (2 * np.pi) - np.pi
    heading_rate_command = KP_HEADING * err
    steering = np.arctan(wheelbase * heading_rate_command / v_nz)
    return clamp(steering, -max_steering, max_steering)
