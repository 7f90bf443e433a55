"""Human drivers: IDM acceleration, MOBIL lane changes and the steering cascade.

All functions work on whole arrays of vehicles.  They follow highway-env's
``IDMVehicle.act`` / ``change_lane_policy`` / ``mobil`` / ``steering_control`` so that
grdf's traffic can be cross-checked against that simulator (tests/sim).
"""

from __future__ import annotations

import numpy as np

from grdf.sim.idm import IDMParams, idm_acceleration
from grdf.sim.neighbours import NONE, LaneOccupancy, neighbours_in_lane
from grdf.sim.road import Road
from grdf.sim.state import VehicleArrays

ACC_MAX = 6.0  # [m/s^2] highway-env IDMVehicle.ACC_MAX (command clip)
KP_LATERAL = 1.0 / 0.6  # [1/s] highway-env ControlledVehicle.KP_LATERAL
KP_HEADING = 1.0 / 0.2  # [1/s] highway-env ControlledVehicle.KP_HEADING
MAX_STEERING_ANGLE = np.pi / 3  # [rad] highway-env
RAMP_OBSTACLE_LENGTH = 2.0  # [m] highway-env RoadObject.LENGTH of the merge obstacle


def _take(a: np.ndarray, idx: np.ndarray, fill: float = 0.0) -> np.ndarray:
    """a[idx] with ``fill`` where idx is NONE."""
    return np.where(idx != NONE, a[np.maximum(idx, 0)], fill)


def pair_acceleration(
    v: VehicleArrays, ego: np.ndarray, front: np.ndarray, params: IDMParams
) -> np.ndarray:
    """IDM acceleration of vehicles ``ego`` behind ``front`` judged with ``params``.

    Mirrors ``IDMVehicle.acceleration(ego_vehicle, front_vehicle)`` where the *calling*
    vehicle's constants are ``params``: 0 where ego is NONE, free road where front is NONE.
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


def mobil_decisions(
    v: VehicleArrays, road: Road, occ: LaneOccupancy, deciders: np.ndarray
) -> np.ndarray:
    """New target lane of each vehicle in ``deciders`` by MOBIL (its own lane if none).

    highway-env checks the left then the right side lane and keeps the last that
    passes, so "right" wins when both pass; ramp vehicles (a planned route) need only
    the two safety criteria and may only move left, inside the merge zone.
    """
    new_target = v.lane[deciders].copy()
    if deciders.size == 0:
        return new_target
    lane = v.lane[deciders]
    params = v.idm(deciders)
    on_ramp = road.has_ramp & (lane == road.lanes_count)
    cur_front, cur_rear = neighbours_in_lane(occ, lane, deciders, v.x)
    for side in (-1, +1):
        cand = lane + side
        allowed = (cand >= 0) & (cand < road.lanes_count)
        allowed &= np.where(on_ramp, (side == -1) & road.in_merge_zone(v.x[deciders]), True)
        if not allowed.any():
            continue
        new_front, new_rear = neighbours_in_lane(occ, np.where(allowed, cand, -1), deciders, v.x)
        # Safety: the new follower must not brake harder than b_safe.
        new_following_a = pair_acceleration(v, new_rear, new_front, params)
        new_following_pred_a = pair_acceleration(v, new_rear, deciders, params)
        ok = allowed & (new_following_pred_a >= -v.max_braking_imposed[deciders])
        self_pred_a = pair_acceleration(v, deciders, new_front, params)
        # Route (ramp) vehicles: own braking must be safe too, no incentive needed.
        ok_route = ok & (self_pred_a >= -v.max_braking_imposed[deciders])
        # Others: MOBIL incentive with politeness p.
        self_a = pair_acceleration(v, deciders, cur_front, params)
        old_following_a = pair_acceleration(v, cur_rear, deciders, params)
        old_following_pred_a = pair_acceleration(v, cur_rear, cur_front, params)
        gain = (self_pred_a - self_a + v.politeness[deciders] * (
            new_following_pred_a - new_following_a + old_following_pred_a - old_following_a))
        ok_incentive = ok & (gain >= v.min_acc_gain[deciders])
        passed = np.where(on_ramp, ok_route, ok_incentive)
        new_target = np.where(passed, cand, new_target)
    return new_target


def abort_conflicting_changes(v: VehicleArrays, changing: np.ndarray) -> np.ndarray:
    """Which ongoing lane changes to abort (highway-env's rule).

    A vehicle changing lane aborts when another vehicle, not yet in that lane but also
    changing into it, is ahead of it closer than the desired gap.
    """
    abort = np.zeros(changing.shape, dtype=bool)
    if changing.size < 2:
        return abort
    tgt = v.target_lane[changing]
    # Pairs among changers with the same target lane; changers are few, so pairwise is cheap.
    same = (tgt[:, None] == tgt[None, :]) & ~np.eye(changing.size, dtype=bool)
    other_not_in = v.lane[changing][None, :] != tgt[:, None]
    d = v.x[changing][None, :] - v.x[changing][:, None]
    e = changing
    params = v.idm(e)
    dv = v.speed[e][:, None] - v.speed[e][None, :] * np.cos(v.heading[e][None, :] - v.heading[e][:, None])
    ab = -params.comfort_acc_max * params.comfort_acc_min
    d_star = (params.jam_distance[:, None] + 0.5 * (v.length[e][:, None] + v.length[e][None, :])
              + v.speed[e][:, None] * params.time_headway[:, None]
              + v.speed[e][:, None] * dv / (2 * np.sqrt(ab))[:, None])
    abort = (same & other_not_in & (d > 0) & (d < d_star)).any(axis=1)
    return abort


def idm_command(
    v: VehicleArrays, road: Road, occ: LaneOccupancy, idx: np.ndarray
) -> np.ndarray:
    """Longitudinal command of HDVs ``idx``: IDM on the current lane, and on the target
    lane while changing (the smaller), the ramp obstacle on the ramp, clipped to ACC_MAX."""
    params = v.idm(idx)
    front, _ = neighbours_in_lane(occ, v.lane[idx], idx, v.x)
    acc = pair_acceleration(v, idx, front, params)
    changing = v.target_lane[idx] != v.lane[idx]
    if changing.any():
        tfront, _ = neighbours_in_lane(occ, np.where(changing, v.target_lane[idx], -1), idx, v.x)
        acc_t = pair_acceleration(v, idx, tfront, params)
        acc = np.where(changing, np.minimum(acc, acc_t), acc)
    if road.has_ramp:
        on_ramp = v.lane[idx] == road.lanes_count
        if on_ramp.any():
            acc_o = ramp_obstacle_acceleration(v, idx, road.config.merge_end, params)
            acc = np.where(on_ramp, np.minimum(acc, acc_o), acc)
    return np.clip(acc, -ACC_MAX, ACC_MAX)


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
    heading_command = np.arcsin(np.clip(lateral_speed_command / v_nz, -1.0, 1.0))
    heading_ref = np.clip(heading_command, -np.pi / 4, np.pi / 4)
    err = (heading_ref - heading + np.pi) % (2 * np.pi) - np.pi
    heading_rate_command = KP_HEADING * err
    steering = np.arctan(wheelbase * heading_rate_command / v_nz)
    return np.clip(steering, -max_steering, max_steering)
