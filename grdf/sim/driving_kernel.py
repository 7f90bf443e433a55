"""The simulator's per-vehicle steps as compiled loops.

Each loop does what a NumPy function of :mod:`grdf.sim` does, vehicle by vehicle (the
NumPy steps stay as the reference, most as a ``*_numpy`` function, and run when numba is
missing or ``grdf.jit.JIT`` is off):

* :func:`neighbours_loop` -- :func:`grdf.sim.neighbours.neighbours_in_lane` (two binary
  searches per query on the sorted lane keys, NumPy's ``searchsorted`` rules, NaN last);
* :func:`pair_loop` -- :func:`grdf.sim.drivers.pair_terms` (the IDM acceleration of each
  (ego, front) pair with the given driver's constants, and the pair's bumper gap);
* :func:`table_loop`, :func:`follow_loop` -- :func:`grdf.sim.drivers.driver_table` and
  :func:`grdf.sim.drivers.lane_following` (neighbours and pairs in one pass);
* :func:`mobil_loop` -- :func:`grdf.sim.drivers.mobil_from_table`;
* :func:`abort_loop` -- :func:`grdf.sim.drivers.abort_conflicting_changes`;
* :func:`ramp_loop`, :func:`steering_loop` -- the ramp obstacle's IDM and
  :func:`grdf.sim.drivers.steering_cascade`;
* :func:`integrate_loop` -- :func:`grdf.sim.step.integrate`;
* :func:`membership_loop` -- the memberships of :func:`grdf.sim.neighbours.lane_occupancy`
  (its sort stays NumPy's).

Every value is the same IEEE operation on the same operands in the same order as the
NumPy steps: ``np.maximum(a, b)`` and ``np.minimum(a, b)`` return ``b`` when the two are
equal, Python's ``min`` / ``max`` where the reference uses them, ``np.square`` is ``x * x``,
``pow``, ``sqrt``, ``cos``, ``sin``, ``tan``, ``asin`` and ``atan`` are the C library's in both
(the NumPy steps take ``pow``, ``tan``, ``asin`` and ``atan`` from :mod:`grdf.libm`; NumPy's
``sqrt``, ``cos`` and ``sin`` are the C library's), and nothing is summed, so the
results are the same doubles (``tests/sim/test_driving_kernel.py``;
``benchmarks/loop_digest.py`` on whole episodes).
"""

from __future__ import annotations

import math

import numpy as np

from grdf.jit import compiled
from grdf.jit_rules import clamp as _clamp
from grdf.jit_rules import maximum as _maximum
from grdf.jit_rules import minimum as _minimum

__all__ = ["abort_loop", "follow_loop", "mobil_loop", "neighbours_loop", "pair_loop", "ramp_loop",
           "steering_loop", "table_loop", "integrate_loop", "membership_loop"]

LANE_KEY = 1.0e7  # [m] grdf.sim.neighbours.LANE_KEY
NOT_ZERO_EPS = 1e-2  # grdf.sim.idm.NOT_ZERO_EPS
NONE = -1


@compiled
def _less(a: float, b: float) -> bool:
    """NumPy's sort order of doubles: NaN after everything."""
    return a < b or (b != b and a == a)


@compiled
def _search(keys: np.ndarray, q: float, right: bool) -> int:
    """``np.searchsorted(keys, q, side)``: the first index whose key is not below ``q``
    (left) or above it (right)."""
    lo, hi = 0, keys.size
    while lo < hi:
        mid = (lo + hi) >> 1
        if (not _less(q, keys[mid])) if right else _less(keys[mid], q):
            lo = mid + 1
        else:
            hi = mid
    return lo


@compiled
def _neighbour(occ: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
               ln: int, qv: int, x: np.ndarray) -> tuple[int, int]:
    """Front and rear vehicle of vehicle ``qv`` on lane ``ln`` (``NONE``: none, or a lane
    out of range); ``occ`` the occupancy's keys, vehicles, key lanes, membership and the
    vehicles' roads (empty: one road)."""
    keys, vehicle, key_lane, member, group = occ
    n_lanes, m = member.shape[0], keys.size
    if ln < 0 or ln >= n_lanes or m == 0:
        return NONE, NONE
    is_member = member[ln, qv]
    if group.size:
        ln = group[qv] * n_lanes + ln
    q = ln * LANE_KEY + x[qv]
    left = _search(keys, q, False)
    pos_f = _search(keys, q, True) if is_member else left
    front = vehicle[pos_f] if pos_f < m and key_lane[pos_f] == ln else NONE
    rear = vehicle[left - 1] if left - 1 >= 0 and key_lane[left - 1] == ln else NONE
    return front, rear


@compiled
def neighbours_loop(occ: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                    lane: np.ndarray, query: np.ndarray,
                    x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Front and rear vehicle of each ``query`` on lane ``lane`` (:func:`_neighbour`)."""
    front = np.empty(query.size, dtype=np.int64)
    rear = np.empty(query.size, dtype=np.int64)
    for k in range(query.size):
        front[k], rear[k] = _neighbour(occ, lane[k], query[k], x)
    return front, rear


@compiled
def _idm(speed: float, target: float, gap: float, dv: float, has_front: bool,
         p: np.ndarray, j: int) -> float:
    """:func:`grdf.sim.idm.idm_acceleration` of one pair with the constants ``p[:, j]``
    (rows a, -b, s0, T, delta, gap offset)."""
    a_max, delta, c_off = p[0, j], p[4, j], p[5, j]
    free = a_max * (1.0 - (_maximum(speed, 0.0) / _maximum(abs(target), NOT_ZERO_EPS)) ** delta)
    if not has_front:
        return free - 0.0
    s_star = _desired_gap(speed, dv, p, j)
    ratio = (s_star + c_off) / _maximum(abs(gap + c_off), NOT_ZERO_EPS)
    return free - a_max * (ratio * ratio)


@compiled
def _desired_gap(speed: float, dv: float, p: np.ndarray, j: int) -> float:
    """:func:`grdf.sim.idm.desired_gap` with the constants ``p[:, j]``: Treiber's floor
    where the gap offset is 0."""
    a_max, a_min, s0, t_h, c_off = p[0, j], p[1, j], p[2, j], p[3, j], p[5, j]
    ab = -a_max * a_min
    headway = speed * t_h
    closing = speed * dv / (2.0 * math.sqrt(ab))
    if c_off == 0.0:
        return s0 + _maximum(headway + closing, 0.0)
    return s0 + headway + closing


@compiled
def _pair(e: int, f: int, state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                       np.ndarray], p: np.ndarray, j: int) -> tuple[float, float]:
    """IDM acceleration of ``e`` behind ``f`` (``NONE``: none) with the constants ``p[:, j]``,
    and their bumper gap (:func:`grdf.sim.drivers.pair_terms_numpy` of one pair)."""
    speed, heading, target, xc, length = state
    a, b = max(e, 0), max(f, 0)
    dv = speed[a] - speed[b] * math.cos(heading[b] - heading[a])
    gap = xc[b] - xc[a] - 0.5 * (length[b] + length[a])
    acc = _idm(speed[a], target[a], gap, dv, f != NONE, p, j)
    return (acc if e != NONE else 0.0), gap


@compiled
def pair_loop(ego: np.ndarray, front: np.ndarray, state: tuple[np.ndarray, np.ndarray,
                                                                np.ndarray, np.ndarray,
                                                                np.ndarray],
              p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(k, n) IDM accelerations and bumper gaps of the pairs ``ego`` behind ``front``
    ((k, n) slots, ``NONE`` for none), column j judged with the constants ``p[:, j]``;
    ``state`` the slots' speed, heading, target speed, body-centre x and length."""
    acc = np.empty(ego.shape)
    gap = np.empty(ego.shape)
    for r in range(ego.shape[0]):
        for j in range(ego.shape[1]):
            acc[r, j], gap[r, j] = _pair(ego[r, j], front[r, j], state, p, j)
    return acc, gap


@compiled
def table_loop(occ: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
               me: np.ndarray, lane: np.ndarray, state: tuple[np.ndarray, np.ndarray,
                                                              np.ndarray, np.ndarray,
                                                              np.ndarray],
               p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`grdf.sim.drivers.driver_table` of the vehicles ``me`` (lanes ``lane``): their
    front and rear on the current, left and right lane (3, n) and the nine pairs' IDM
    accelerations and gaps (9, n), each with the decider's constants ``p[:, me[j]]``
    (``p`` over all slots)."""
    n = me.size
    front = np.empty((3, n), dtype=np.int64)
    rear = np.empty((3, n), dtype=np.int64)
    acc = np.empty((9, n))
    gap = np.empty((9, n))
    xc = state[3]
    for j in range(n):
        i = me[j]
        for k in range(3):
            ln = lane[j] if k == 0 else (lane[j] - 1 if k == 1 else lane[j] + 1)
            front[k, j], rear[k, j] = _neighbour(occ, ln, i, xc)
        cf, cr = front[0, j], rear[0, j]
        egos = (i, cr, cr, rear[1, j], rear[1, j], i, rear[2, j], rear[2, j], i)
        fronts = (cf, i, cf, front[1, j], i, front[1, j], front[2, j], i, front[2, j])
        for r in range(9):
            acc[r, j], gap[r, j] = _pair(egos[r], fronts[r], state, p, i)
    return front, rear, acc, gap


@compiled
def follow_loop(occ: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                me: np.ndarray, lane: np.ndarray, state: tuple[np.ndarray, np.ndarray,
                                                               np.ndarray, np.ndarray,
                                                               np.ndarray],
                p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`grdf.sim.drivers.lane_following`: each vehicle's leader on lane ``lane[j]``,
    its IDM acceleration behind it with its own constants ``p[:, me[j]]`` and their gap."""
    front = np.empty(me.size, dtype=np.int64)
    acc = np.empty(me.size)
    gap = np.empty(me.size)
    for j in range(me.size):
        i = me[j]
        front[j] = _neighbour(occ, lane[j], i, state[3])[0]
        acc[j], gap[j] = _pair(i, front[j], state, p, i)
    return front, acc, gap


# the constants' order in ``mobil_loop``'s ``c``
(LANES, HAS_RAMP, MERGE_START, MERGE_END, GAP_ACCEPTANCE, MIN_CHANGE_GAP,
 EMERGENCY_DECEL) = range(7)
NO_GAP = 1.0e6  # [m] grdf.sim.drivers.NO_GAP


@compiled
def _gaps_ok(g_front: float, g_rear: float, dv2_rear: float, dv2_front: float,
             gap_min: float, b_rear: float, b_own: float) -> bool:
    """:func:`grdf.sim.drivers.gaps_acceptable` of one side lane."""
    room_r, room_f = g_rear - gap_min, g_front - gap_min
    return (room_f >= 0.0 and room_r >= 0.0 and dv2_rear <= 2.0 * b_rear * room_r
            and dv2_front <= 2.0 * b_own * room_f)


@compiled
def _side_ok(side: int, j: int, i: int, table: tuple[np.ndarray, np.ndarray, np.ndarray,
                                                      np.ndarray],
             drivers: tuple[np.ndarray, ...], c: np.ndarray) -> bool:
    """The safety part of MOBIL for changing to side lane ``side`` (0 left, 1 right) of the
    decider in column ``j`` (slot ``i``): the new follower's braking, or for a forcing
    driver its making room, and the physical gap acceptance."""
    acc, gap, front, rear = table
    speed, b_safe, f_decel, held, patience, f_gap, acc_min = drivers[:7]
    f, r = front[1 + side, j], rear[1 + side, j]
    g_front = gap[5 + 3 * side, j] if f != NONE else NO_GAP
    g_rear = gap[4 + 3 * side, j] if r != NONE else NO_GAP
    dv_r = _maximum(speed[max(r, 0)] - speed[i], 0.0)
    dv_f = _maximum(speed[i] - speed[max(f, 0)], 0.0)
    dv2_r, dv2_f = dv_r * dv_r, dv_f * dv_f
    safe = acc[4 + 3 * side, j] >= -b_safe[i]
    if not safe and f_decel[i] > 0 and held[i] >= patience[i]:
        safe = _gaps_ok(g_front, g_rear, dv2_r, dv2_f, f_gap[i], f_decel[i], -acc_min[i])
    if safe and c[GAP_ACCEPTANCE] != 0.0:
        b_max = c[EMERGENCY_DECEL]
        safe = _gaps_ok(g_front, g_rear, dv2_r, dv2_f, c[MIN_CHANGE_GAP], b_max, b_max)
    return safe


@compiled
def mobil_loop(me: np.ndarray, lane: np.ndarray, x: np.ndarray,
               table: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
               drivers: tuple[np.ndarray, ...], c: np.ndarray) -> np.ndarray:
    """:func:`grdf.sim.drivers.mobil_from_table`'s new target lane of the deciders ``me``
    (lanes ``lane``); ``table`` their driver table's acc, gap, front, rear; ``drivers`` the
    slots' speed, max_braking_imposed, forced_decel, held, forced_patience, forced_gap,
    comfort_acc_min, politeness, min_acc_gain; ``c`` the constants in the order above."""
    acc = table[0]
    politeness, min_gain, b_safe = drivers[7], drivers[8], drivers[1]
    out = np.empty(me.size, dtype=np.int64)
    for j in range(me.size):
        i, ln = me[j], lane[j]
        on_ramp = c[HAS_RAMP] != 0.0 and ln == c[LANES]
        new = ln
        for side in range(2):  # left, then right: the last that passes wins
            cand = ln - 1 if side == 0 else ln + 1
            allowed = 0 <= cand < c[LANES]
            if on_ramp:
                allowed = allowed and side == 0 and c[MERGE_START] <= x[i] <= c[MERGE_END]
            if not (allowed and _side_ok(side, j, i, table, drivers, c)):
                continue
            self_pred = acc[5 + 3 * side, j]
            if on_ramp:
                passed = self_pred >= -b_safe[i]
            else:
                gain = self_pred - acc[0, j] + politeness[i] * (
                    acc[4 + 3 * side, j] - acc[3 + 3 * side, j] + acc[2, j] - acc[1, j])
                passed = gain >= min_gain[i]
            if passed:
                new = cand
        out[j] = new
    return out


@compiled
def abort_loop(e: np.ndarray, o: np.ndarray, lanes: tuple[np.ndarray, np.ndarray],
               group: np.ndarray, state: tuple[np.ndarray, np.ndarray, np.ndarray,
                                               np.ndarray], p: np.ndarray) -> np.ndarray:
    """:func:`grdf.sim.drivers.abort_conflicting_changes`: whether each changer ``e``
    has another vehicle of ``o`` changing into its target lane (not yet in it, same road)
    ahead of it closer than its desired gap; ``lanes`` the slots' lane and target lane,
    ``group`` their roads (empty: one), ``state`` their body-centre x, length, speed and
    heading, ``p`` the changers' IDM constants (6, len(e))."""
    lane, target = lanes
    xc, length, speed, heading = state
    out = np.zeros(e.size, dtype=np.bool_)
    for a in range(e.size):
        i = e[a]
        for k in range(o.size):
            j = o[k]
            if target[j] != target[i] or i == j or lane[j] == target[i] or not xc[j] > xc[i]:
                continue
            if group.size and group[i] != group[j]:
                continue
            gap = xc[j] - xc[i] - 0.5 * (length[j] + length[i])
            dv = speed[i] - speed[j] * math.cos(heading[j] - heading[i])
            if gap < _desired_gap(speed[i], dv, p, a):
                out[a] = True
                break
    return out


@compiled
def ramp_loop(idx: np.ndarray, state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
              p: np.ndarray, merge_end: float, obstacle_length: float) -> np.ndarray:
    """:func:`grdf.sim.drivers.ramp_obstacle_acceleration`: the IDM acceleration of each
    slot ``idx`` towards the standing obstacle at the merge zone's end; ``state`` the
    slots' body-centre x, length, speed and target speed, ``p`` their IDM constants."""
    xc, length, speed, target = state
    out = np.empty(idx.size)
    for j in range(idx.size):
        i = idx[j]
        gap = merge_end - xc[i] - 0.5 * (length[i] + obstacle_length)
        out[j] = _idm(speed[i], target[i], gap, speed[i], True, p, j)
    return out


@compiled
def steering_loop(lateral: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                  max_steering: np.ndarray, gains: tuple[float, float],
                  max_heading: float) -> np.ndarray:
    """:func:`grdf.sim.drivers.steering_cascade` of each vehicle: ``lateral`` its y,
    heading, speed, lane-centre y and wheelbase, ``max_steering`` its limit (one or one
    each), ``gains`` the (capped) lateral and heading gains."""
    y, heading, speed, y_target, wheelbase = lateral
    kp_lat, kp = gains
    out = np.empty(y.size)
    for i in range(y.size):
        s = speed[i]
        v_nz = s if abs(s) > 1e-2 else (1e-2 if s >= 0 else -1e-2)
        lateral_speed_command = -kp_lat * (y[i] - y_target[i])
        heading_command = math.asin(_clamp(lateral_speed_command / v_nz, -1.0, 1.0))
        heading_ref = _clamp(heading_command, -max_heading, max_heading)
        err = (heading_ref - heading[i] + math.pi) % (2 * math.pi) - math.pi
        steering = math.atan(wheelbase[i] * (kp * err) / v_nz)
        lim = max_steering[i] if max_steering.size > 1 else max_steering[0]
        out[i] = _clamp(steering, -lim, lim)
    return out


@compiled
def integrate_loop(motion: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                 np.ndarray],
                   body: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                   timers: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                   dt: float, max_speed: float) -> None:
    """:func:`grdf.sim.step.integrate` in place: the kinematic bicycle about the rear axle
    by explicit Euler (``motion``: x, y, heading, speed, accel, steering; ``body``:
    wheelbase, length, rear overhang and the body centres xc, yc to refresh; ``timers``:
    MOBIL timer, time held, forced_below, target speed)."""
    x, y, heading, speed, accel, steering = motion
    wheelbase, length, overhang, xc, yc = body
    timer, held, forced_below, target = timers
    for i in range(x.size):
        spd, hdg = speed[i], heading[i]
        a = _minimum(accel[i], max_speed - spd) if spd > max_speed else accel[i]
        a = _maximum(a, -spd / dt)
        accel[i] = a
        x[i] = x[i] + spd * math.cos(hdg) * dt
        y[i] = y[i] + spd * math.sin(hdg) * dt
        h = hdg + spd * math.tan(steering[i]) / _maximum(wheelbase[i], 1e-3) * dt
        heading[i] = h
        off = 0.5 * length[i] - overhang[i]
        xc[i] = x[i] + off * math.cos(h)
        yc[i] = y[i] + off * math.sin(h)
        s = _maximum(spd + a * dt, 0.0)
        speed[i] = s
        timer[i] = timer[i] + dt
        held[i] = held[i] + dt if s < forced_below[i] * target[i] else 0.0


@compiled
def membership_loop(road: tuple[np.ndarray, np.ndarray, np.ndarray, float],
                    bodies: tuple[np.ndarray, np.ndarray, np.ndarray], margin: np.ndarray,
                    group: np.ndarray, extra: tuple[np.ndarray, np.ndarray]
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """:func:`grdf.sim.neighbours.lane_occupancy` before its sort: the (lanes, N)
    membership and, lane by lane then vehicle by vehicle (``np.nonzero``'s order), each
    membership's lane (``group * lanes + lane`` with roads), vehicle and key.  ``road``:
    lane centres, x extents and width; ``bodies``: x, y, active; ``margin`` one or one
    per vehicle; ``extra`` (lanes, vehicles) memberships to add."""
    lane_y, x_min, x_max, width = road
    x, y, active = bodies
    n_l, n = lane_y.size, x.size
    member = np.zeros((n_l, n), dtype=np.bool_)
    for k in range(n_l):
        for i in range(n):
            m = margin[i] if margin.size > 1 else margin[0]
            member[k, i] = (active[i] and abs(y[i] - lane_y[k]) <= 0.5 * width + m
                            and x[i] >= x_min[k] and x[i] <= x_max[k])
    for e in range(extra[0].size):
        member[extra[0][e], extra[1][e]] = True
    count = 0
    for k in range(n_l):
        for i in range(n):
            count += member[k, i]
    lane = np.empty(count, dtype=np.int64)
    veh = np.empty(count, dtype=np.int64)
    keys = np.empty(count)
    c = 0
    for k in range(n_l):
        for i in range(n):
            if member[k, i]:
                lane[c] = group[i] * n_l + k if group.size else k
                veh[c] = i
                keys[c] = lane[c] * LANE_KEY + x[i]
                c += 1
    return member, lane, veh, keys
