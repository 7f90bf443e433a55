"""Werling et al. (2010) lattice planner in the road frame (paper Section III.B).

The road is straight, so the Frenet frame *is* the road frame: s = x (along the
road) and d = y (across it).  Candidates are built per horizon T:

* lateral: quintics from the current (d, d', d'') to a target centre line
  (the decision's target lane centre and the current lane centre, plus
  optional offsets) with d' = d'' = 0 at T;
* longitudinal: quartic *velocity keeping* to end speeds around the reference
  speed, the current speed, a full stop and, per horizon, the strongest speed
  change the limits allow (``reach_fraction``: so that a car far from its
  reference speed, e.g. at standstill, can always move towards it); quintic
  *following* of the decision's reference vehicle at s_lead(T) - gap; quintic
  *following* of the lane leader of the current and of the target lane at a
  time-gap distance (the most constraining vehicle ahead whose predicted box
  enters that lane's corridor: vehicles in it and vehicles cutting into it);
  and, in stop mode, a quintic *stop* at the given s, which then also acts as a
  virtual wall that no longitudinal candidate may pass.

Every lateral candidate is combined with every longitudinal one of the same T.
All candidates are evaluated on one time grid up to the longest horizon (past
its own T a candidate continues at its end velocity), checked by the dynamic
stability checker and against predicted vehicles (cheapest first, until the
cheapest feasible one is certain), and the cheapest feasible is returned.

If none is feasible, *braking* candidates are tried: jerk-limited
constant-deceleration profiles (``brake_levels`` x ``max_decel``, and the
quickest jerk-limited one) down to a stop or to the speed of the vehicle ahead
in the current lane, keeping to that lane.  Polynomials spread a speed change
over their horizon (a quartic to rest peaks at 1.5 x its mean deceleration), so
they cannot brake as hard as the car can; these can, so that hard braking is a
checked manoeuvre (reason "ok (braking)") rather than only the emergency
fallback.  If none of these is feasible either -- not even braking at
``max_decel`` -- an explicit emergency-braking trajectory is returned, flagged
``emergency``: full braking, at the car's ``emergency_decel`` and
``emergency_jerk`` rather than the ordinary limits.

Feasible = within the dynamic limits, no predicted box overlap (margins
included) and a safe end state: at the end of the grid the ego can still brake
to its standstill gap behind every vehicle ahead in its corridor (terminal
check, see :func:`check_collisions`: a horizon must not end in an inevitable
collision).  Margin and standstill gap bound the approach: a vehicle already
closer than them now must only not come closer (a stopped ego may stay put).  The cost adds, to efficiency, comfort, lateral
offset and reference-gap terms, a *headway* term: the squared shortfall of the
bumper gap to the nearest vehicle ahead in the corridor below the time-gap
distance ``obstacle_gap + obstacle_time_gap * v`` (not when that vehicle is the
decision's reference vehicle, whose gap is the decision layer's business), so
the ego keeps an ACC-like gap to traffic ahead instead of closing in to the
hard limits.

Approximations (all stated next to the code):
* Curvature and lateral acceleration are computed exactly from the Cartesian
  derivatives (straight road): kappa = (s' d'' - d' s'') / v^3 and
  a_lat = v^2 kappa, with v = |(s', d')| floored at ``speed_floor`` to guard
  the division at standstill (so at very low speed curvature is under-, not
  over-estimated; the heading check bounds sideways motion there).
* Other vehicles are predicted with constant longitudinal acceleration, speed
  clipped at >= 0 (they stop, never reverse), and constant lateral speed until
  they reach the next lane centre in their direction of motion (a lane change
  ends on a centre line), displacement capped at ``lateral_prediction_cap``.
* Collision: axis-aligned bounding boxes of the oriented bodies (conservative:
  each contains its oriented rectangle; a vehicle predicted on its centre line
  is aligned with the road) inflated by longitudinal/lateral margins.
* Responsibility for vehicles behind: those behind the ego and overlapping it
  laterally at t = 0 (its followers in its own lane) are ignored; those behind
  it in other lanes count only at samples where the ego's body leaves its
  current lane (a faster car merging in *behind* the ego must keep clear, as a
  follower must; the ego changing lanes in front of it must not cut it off).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from grdf import libm
from grdf.errors import ConfigError, params_or_default
from grdf.planning.checks import (
    _Pairs,
    collision_terms,
    dynamics_ok,
    ego_extents,
    ego_in_lane,
    lateral_dynamics_ok,
    make_pairs,
    starts_behind,
)
from grdf.planning.polynomials import evaluate, quintic_coeffs
from grdf.planning.prediction import (
    Boxes,
    drop_followers,
    near_pairs,
    predict_boxes,
    predict_constant_accel,
)
from grdf.planning.types import (
    DEFAULT_PARAMS,
    EPS,
    Decision,
    FollowTarget,
    FrenetState,
    LatticeParams,
    PlanResult,
    Surroundings,
)
from grdf.sim.road import lane_index


def time_grid(params: LatticeParams) -> np.ndarray:
    """Common time grid (K,) from 0 to the longest horizon, step ``params.dt``."""
    k = int(np.ceil(params.t_max / params.dt - 1e-9))
    return np.arange(k + 1) * params.dt


class _Grid(NamedTuple):
    """The planner's time grid and polynomial bases, cached per (horizons, dt)."""

    t: np.ndarray  # [s] (K,)
    T: np.ndarray  # [s] (H,) horizons
    h_idx: np.ndarray  # (H,) grid index of each horizon
    basis: np.ndarray  # (H * 6, 4 K): [t^i, d/dt, d2/dt2, d3/dt3] at min(t, T_h), jerk 0 past T
    past: np.ndarray  # [s] (H, K) time since T_h (0 before)


@functools.lru_cache(maxsize=32)
def _grid(horizons: tuple[float, ...], dt: float) -> _Grid:
    """Grid and bases of :func:`_evaluate_rows` (read-only arrays)."""
    t = np.arange(int(np.ceil(max(horizons) / dt - 1e-9)) + 1) * dt
    T = np.asarray(horizons, dtype=float)
    h_idx = np.rint(T / dt).astype(int)
    n_k, n_h = t.size, T.size
    basis = np.zeros((n_h, 6, 4, n_k))
    for h in range(n_h):
        te = np.minimum(t, T[h])
        for i in range(6):
            basis[h, i, 0] = libm.array_power(te, i)
            if i >= 1:
                basis[h, i, 1] = i * libm.array_power(te, i - 1)
            if i >= 2:
                basis[h, i, 2] = i * (i - 1) * libm.array_power(te, i - 2)
            if i >= 3:
                basis[h, i, 3] = np.where(t > T[h], 0.0, i * (i - 1) * (i - 2) * libm.array_power(te, i - 3))
    past = np.maximum(t[None, :] - T[:, None], 0.0)
    for a in (t, T, h_idx, basis, past):
        a.setflags(write=False)
    return _Grid(t, T, h_idx, basis.reshape(n_h * 6, 4 * n_k), past)


def _evaluate_rows(
    coeffs: np.ndarray, h_of_row: np.ndarray, g: _Grid, blocks: list[int] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(p, v, a, j) (R, K) of polynomials with horizons T[h_of_row] on the grid.

    Same as :func:`grdf.planning.polynomials.evaluate` with ``stop_at_zero``: past its
    T a row continues at its end acceleration until its speed reaches 0 (one block
    matrix product with the cached bases, then the continuation).  ``blocks`` (row
    offsets, first 0, last R) splits the product into one per block of rows (one per plan
    request of :func:`grdf.planning.batch.plan_batch`: the very BLAS call a lone plan
    makes, and below the size at which BLAS starts threads -- on busy cores those cost
    tens of ms).
    """
    n_r, n_h, n_k = coeffs.shape[0], g.T.size, g.t.size
    z = np.zeros((n_r, n_h, 6))
    rows = np.arange(n_r)
    z[rows, h_of_row] = coeffs
    z2 = z.reshape(n_r, n_h * 6)
    if blocks is None:
        val = (z2 @ g.basis).reshape(n_r, 4, n_k)
    else:
        val = np.empty((n_r, 4, n_k))
        flat = val.reshape(n_r, 4 * n_k)
        for lo, hi in zip(blocks[:-1], blocks[1:]):
            flat[lo:hi] = z2[lo:hi] @ g.basis
    pos, vel, acc, jerk = val[:, 0], val[:, 1], val[:, 2], val[:, 3]
    k_t = g.h_idx[h_of_row]
    v_t, a_t = vel[rows, k_t][:, None], acc[rows, k_t][:, None]
    t_stop = np.where(a_t < 0.0, np.maximum(v_t, 0.0) / np.maximum(-a_t, 1e-12), np.inf)
    past = g.past[h_of_row]
    dts = np.minimum(past, t_stop)
    pos += dts * (v_t + 0.5 * a_t * dts)
    vel += a_t * dts
    np.copyto(acc, 0.0, where=past > t_stop)
    return pos, vel, acc, jerk


def _quintic_into(
    out: np.ndarray,
    s0: float | np.ndarray,
    v0: float | np.ndarray,
    a0: float | np.ndarray,
    s1: np.ndarray,
    v1: float | np.ndarray,
    a1: float | np.ndarray,
    T: np.ndarray,
) -> None:
    """Quintic coefficients (as :func:`quintic_coeffs`, no checks) written into out (R, 6)."""
    T2 = T * T
    T3 = T2 * T
    h = s1 - s0
    out[:, 0], out[:, 1], out[:, 2] = s0, v0, 0.5 * a0
    out[:, 3] = (20.0 * h - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T2) / (2.0 * T3)
    out[:, 4] = (-30.0 * h + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T2) / (
        2.0 * T3 * T
    )
    out[:, 5] = (12.0 * h - 6.0 * (v1 + v0) * T + (a1 - a0) * T2) / (2.0 * T3 * T2)


def _quartic_into(
    out: np.ndarray,
    s0: float | np.ndarray,
    v0: float | np.ndarray,
    a0: float | np.ndarray,
    v1: np.ndarray,
    T: np.ndarray,
) -> None:
    """Quartic coefficients to (v1, a = 0) at T (as :func:`quartic_coeffs`) into out (R, 6)."""
    dv = v1 - v0 - a0 * T
    out[:, 0], out[:, 1], out[:, 2], out[:, 5] = s0, v0, 0.5 * a0, 0.0
    out[:, 3] = (3.0 * dv + a0 * T) / (3.0 * T * T)
    out[:, 4] = (-a0 * T - 2.0 * dv) / (4.0 * libm.array_power(T, 3))


def _jerk2(c: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Exact integral of the squared jerk over [0, T] (as :func:`jerk_integral`), (R,)."""
    A, B, D = 6.0 * c[:, 3], 24.0 * c[:, 4], 60.0 * c[:, 5]
    return T * (A * A + T * (A * B + T * ((B * B + 2.0 * A * D) / 3.0
                                          + T * (B * D / 2.0 + T * D * D / 5.0))))  # fmt: skip


class _EndStates(NamedTuple):
    """Longitudinal end states, rows = horizons: quartic (v1) and quintic (s1, v1, a1)."""

    vk_v: np.ndarray  # [m/s] (H, Q) velocity keeping end speeds (end accel 0)
    s1: np.ndarray  # [m] (H, P) quintic end positions
    v1: np.ndarray  # [m/s] (H, P)
    a1: np.ndarray  # [m/s^2] (H, P)
    lead_v: np.ndarray  # [m/s] (Z,) per lateral target lane, its leader's speed at the
    # longest horizon (NaN: no leader)


def velocity_keeping_samples(state: FrenetState, decision: Decision, t_min: float,
                             p: LatticeParams) -> tuple[list[float], bool, bool]:  # fmt: skip
    """The sampled end speeds [m/s] of the velocity-keeping quartics (around the reference,
    the current speed, a stop), and whether the strongest speed-up / slow-down columns are
    added: a sampled end speed is out of reach at the shortest horizon ``t_min`` [s]."""
    v0 = min(max(state.s_d, 0.0), p.max_speed)
    v_end = {min(max(decision.ref_speed + o, 0.0), p.max_speed) for o in p.speed_offsets}
    v_end.add(v0)
    if p.include_stop:
        v_end.add(0.0)
    samples = sorted(v_end)
    if p.reach_fraction <= 0.0:
        return samples, False, False
    up = samples[-1] > v0 + p.reach_fraction * p.max_accel * t_min
    moving = [v for v in samples if v > 0.0]  # (the stop has its own candidates)
    down = bool(moving) and moving[0] < v0 - p.reach_fraction * p.max_decel * t_min
    return samples, up, down


def _velocity_keeping_ends(
    state: FrenetState, decision: Decision, h_idx: np.ndarray, p: LatticeParams
) -> np.ndarray:
    """End speeds (H, Q) of the velocity-keeping quartics: around the reference, the
    current speed, a stop and, per horizon, the strongest reachable speed change."""
    n_h = h_idx.size
    T = h_idx * p.dt
    samples, up, down = velocity_keeping_samples(state, decision, float(T.min()), p)
    if p.reach_fraction <= 0.0:
        return np.tile(np.array(samples), (n_h, 1))
    # plus, per horizon, the strongest speed change within the limits when a sampled
    # end speed is out of reach at the shortest one (so a CAV far from v_ref, e.g. at
    # standstill, can always speed up or slow down towards it)
    v0 = min(max(state.s_d, 0.0), p.max_speed)
    extra = []
    if up:
        extra.append(np.minimum(v0 + p.reach_fraction * p.max_accel * T, p.max_speed))
    if down:
        extra.append(np.maximum(v0 - p.reach_fraction * p.max_decel * T, 0.0))
    vk_v = np.empty((n_h, len(samples) + len(extra)))
    vk_v[:, : len(samples)] = samples
    for i, e in enumerate(extra):
        vk_v[:, len(samples) + i] = e
    return vk_v


_Ends = tuple[np.ndarray, np.ndarray, np.ndarray]  # quintic end (s1, v1, a1), each (H, columns)


def _reference_follow_ends(
    follow: FollowTarget, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, p: LatticeParams
) -> _Ends:
    """Quintic following of the reference vehicle (last prediction column): s_lead(T) - gap
    (+ offsets), at its speed and acceleration."""
    offs = np.asarray(p.follow_gap_offsets)[None, :]
    return (pos[:, -1:] - follow.gap + offs, np.repeat(vel[:, -1:], offs.size, axis=1),
            np.repeat(acc[:, -1:], offs.size, axis=1))  # fmt: skip


def _lane_leader_ends(
    state: FrenetState,
    others: Surroundings,
    pos: np.ndarray,
    vel: np.ndarray,
    acc: np.ndarray,
    boxes: Boxes,
    centres: np.ndarray,
    p: LatticeParams,
) -> tuple[list[_Ends], np.ndarray]:
    """Quintic following of each lateral target lane's leader at a time-gap distance, and
    that leader's speed at the longest horizon per lane (Z,) (NaN: no leader).

    Lane leaders are the vehicles ahead whose predicted box enters the corridor of a
    lateral target's lane at any time (vehicles in it and vehicles cutting into it); per
    horizon the most constraining one is followed; lanes with the same leaders share one
    column.
    """
    n, n_h = others.x.size, pos.shape[0]
    lead_v = np.full(centres.size, np.nan)
    ends: list[_Ends] = []
    if not n:
        return ends, lead_v
    # a box drifts monotonically to its lane: the union of its lateral extents over the
    # horizon is one interval, which must reach into the corridor of the centre
    pad = 0.5 * p.ego_width + p.margin_lat
    y_lo = (boxes.cy - boxes.hy).min(axis=0) - pad  # (N,)
    y_hi = (boxes.cy + boxes.hy).max(axis=0) + pad
    cand = (y_lo[None, :] < centres[:, None]) & (y_hi[None, :] > centres[:, None])
    cand &= (others.x > state.s)[None, :]  # (Z, N)
    s_end = pos[:, :n] - p.ego_length - p.obstacle_gap - p.obstacle_time_gap * vel[:, :n]
    seen: list[np.ndarray] = []
    hh = np.arange(n_h)
    for z, row in enumerate(cand):  # (at most two lateral target lanes)
        if not row.any():
            continue
        j = np.where(row[None, :], s_end, np.inf).argmin(axis=1)  # (H,)
        lead_v[z] = vel[-1, j[-1]]
        if any((j == q).all() for q in seen):
            continue
        seen.append(j)
        ends.append((s_end[hh, j][:, None], vel[hh, j][:, None], acc[hh, j][:, None]))
    return ends, lead_v


def _longitudinal_targets(
    state: FrenetState,
    decision: Decision,
    others: Surroundings,
    pred: tuple[np.ndarray, np.ndarray, np.ndarray],
    boxes: Boxes,
    h_idx: np.ndarray,
    centres: np.ndarray,
    p: LatticeParams,
) -> _EndStates:
    """End states of velocity keeping, following, lane-leader following and stopping.

    ``pred`` holds the predicted (pos, vel, acc) on the grid of the N others and,
    in a last column, of the decision's follow target (if any); ``boxes`` their
    predicted boxes; ``h_idx`` are the grid indices of the horizons.
    """
    n_h = h_idx.size
    vk_v = _velocity_keeping_ends(state, decision, h_idx, p)
    pos, vel, acc = (a[h_idx] for a in pred)  # (H, N [+1])
    ends: list[_Ends] = []
    if decision.follow is not None:
        ends.append(_reference_follow_ends(decision.follow, pos, vel, acc, p))
    leaders, lead_v = _lane_leader_ends(state, others, pos, vel, acc, boxes, centres, p)
    ends += leaders
    if decision.stop_s is not None:  # a quintic stop at stop_s
        ends.append((np.full((n_h, 1), float(decision.stop_s)), np.zeros((n_h, 1)),
                     np.zeros((n_h, 1))))  # fmt: skip
    if not ends:
        e = np.zeros((n_h, 0))
        return _EndStates(vk_v, e, e, e, lead_v)
    if len(ends) == 1:
        return _EndStates(vk_v, *ends[0], lead_v)
    s_c, v_c, a_c = (np.concatenate(col, axis=1) for col in zip(*ends))
    return _EndStates(vk_v, s_c, v_c, a_c, lead_v)


def min_brake_decel(state: FrenetState, v_target: np.ndarray, p: LatticeParams) -> np.ndarray:
    """Deceleration (B,) of the quickest jerk-limited speed change a0 -> -b -> 0 to v_target.

    Ramping at max_jerk j from a0 to -b and back to 0 loses (2 b^2 - a0^2) / (2 j) of
    speed, so b = sqrt((2 j (v0 - v_target) + a0^2) / 2) (it must not be below -a0:
    then even ramping straight back to 0 loses more than v0 - v_target).
    """
    v0 = max(state.s_d, 0.0)
    a0 = float(np.clip(state.s_dd, -p.max_decel, p.max_accel))
    dv = v0 - np.asarray(v_target, dtype=float)
    b = np.sqrt(np.maximum(2.0 * p.max_jerk * dv + a0 * a0, 0.0) / 2.0)
    return np.where(b >= -a0 - 1e-9, b, np.nan)


def brake_profiles(
    state: FrenetState, v_target: np.ndarray, decel: np.ndarray, t: np.ndarray, p: LatticeParams
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Jerk-limited constant-deceleration profiles, one per (v_target, decel) pair (B,).

    The acceleration ramps at ``max_jerk`` j from the current one a0 to -decel (until
    t1), holds it (until t2) and ramps back to 0 (until t3) so as to arrive exactly at
    v_target, then stays there: with r(x) = max(x, 0),
    a(t) = a0 + s1 (t - r(t - t1)) + j (r(t - t2) - r(t - t3)), s1 = -(a0 + decel) / t1,
    integrated in closed form.  Within every limit by construction.
    (:func:`min_brake_decel` gives the decel of the profile without hold.)
    Returns (pos, vel, acc) on the grid, each (B, K), the exact integral of the squared
    jerk (B,) and whether each profile exists (B,) (False when the ego is already at
    or below v_target, or too close to it to ramp in and out).
    """
    j = p.max_jerk
    v0 = max(state.s_d, 0.0)
    a0 = float(np.clip(state.s_dd, -p.max_decel, p.max_accel))
    b, vt = np.asarray(decel, dtype=float), np.asarray(v_target, dtype=float)
    t1 = np.abs(a0 + b) / j  # ramp in
    s1 = np.where(a0 + b > 0.0, -j, j)
    v1 = v0 + 0.5 * (a0 - b) * t1
    t3 = b / j  # ramp out, losing 0.5 b t3
    t2 = (v1 - 0.5 * b * t3 - vt) / b  # hold
    v_peak = v0 + max(a0, 0.0) ** 2 / (2.0 * j)  # an accelerating car first speeds up
    valid = (t2 >= -1e-9) & (vt < v0 - EPS) & (b > EPS) & (b <= p.max_decel + p.tolerance)
    valid &= v_peak <= p.max_speed + p.tolerance
    t2 = t1 + np.maximum(t2, 0.0)
    t3 = t2 + t3
    tt = t[None, :]
    u = np.maximum(tt[None] - np.stack([t1, t2, t3])[:, :, None], 0.0)  # (3, B, K)
    u2 = u * u
    s1c = s1[:, None]
    acc = a0 + s1c * (tt - u[0]) + j * (u[1] - u[2])
    vel = v0 + a0 * tt + 0.5 * s1c * (tt * tt - u2[0]) + 0.5 * j * (u2[1] - u2[2])
    pos = (state.s + v0 * tt + 0.5 * a0 * tt * tt + s1c / 6.0 * (libm.array_power(tt, 3) - u2[0] * u[0])
           + j / 6.0 * (u2[1] * u[1] - u2[2] * u[2]))  # fmt: skip
    jerk2 = j * j * (t1 + (t3 - t2))
    return pos, np.maximum(vel, 0.0), acc, jerk2, valid


def emergency_trajectory(
    state: FrenetState, t: np.ndarray, p: LatticeParams
) -> tuple[np.ndarray, ...]:
    """Full braking (emergency_decel, emergency_jerk) to a stop and a quintic back to the lane
    centre."""
    dt = np.diff(t, prepend=t[0])
    a0 = float(np.clip(state.s_dd, -p.emergency_decel, p.max_accel))
    acc = np.maximum(a0 - p.emergency_jerk * t, -p.emergency_decel)
    vel = max(state.s_d, 0.0) + np.cumsum(0.5 * (acc + np.roll(acc, 1)) * dt)
    stopped = vel <= 0.0
    vel = np.maximum(vel, 0.0)
    acc = np.where(stopped, 0.0, acc)
    pos = state.s + np.cumsum(0.5 * (vel + np.roll(vel, 1)) * dt)
    centre = float(lane_index(state.d, p.lane_width)) * p.lane_width
    c = quintic_coeffs(state.d, state.d_d, state.d_dd, centre, 0.0, 0.0, p.t_max)
    lat = evaluate(c, t, p.t_max)
    return pos, vel, acc, lat.p[0], lat.v[0], lat.a[0]


def _check_inputs(state: FrenetState, decision: Decision, others: Surroundings,
                  p: LatticeParams) -> None:
    """Raise :class:`ConfigError` on non-finite inputs (they would leak NaN), a negative
    reference speed or a target off the road's lanes."""
    if not all(math.isfinite(v) for v in state):
        raise ConfigError("state", state, "finite numbers")
    if not (math.isfinite(decision.target_d) and math.isfinite(decision.ref_speed)):
        raise ConfigError("decision", decision, "finite target_d and ref_speed")
    if decision.ref_speed < 0.0:
        raise ConfigError("decision.ref_speed", decision.ref_speed, "a speed >= 0 [m/s]")
    half, top = 0.5 * p.lane_width, (p.lanes_count - 0.5) * p.lane_width
    if not -half <= decision.target_d <= top:
        raise ConfigError("decision.target_d", decision.target_d,
                          f"a lateral position on the road's {p.lanes_count} lanes, "
                          f"in [{-half:g}, {top:g}] m")
    if decision.follow is not None and not all(math.isfinite(v) for v in decision.follow):
        raise ConfigError("decision.follow", decision.follow, "finite numbers")
    if decision.stop_s is not None and not math.isfinite(decision.stop_s):
        raise ConfigError("decision.stop_s", decision.stop_s, "a finite number or None")
    fields = [a for a in others if a is not None]
    lengths = {np.shape(a) for a in fields}
    if len(lengths) != 1 or len(next(iter(lengths))) != 1:
        raise ConfigError("others", sorted(lengths), "1-D arrays of one length")
    if not np.isfinite(np.concatenate(fields)).all():
        raise ConfigError("others", "non-finite", "finite numbers")


def _predict_all(
    others: Surroundings, decision: Decision, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Constant-accel predictions (K, N [+1]) of the others and the follow target."""
    if decision.follow is None:
        return predict_constant_accel(others.x, others.vx, others.ax, t)
    f = decision.follow
    return predict_constant_accel(
        np.append(others.x, f.s), np.append(others.vx, f.speed), np.append(others.ax, f.accel), t
    )


class _CheckContext(NamedTuple):
    """What the candidate checks of one plan call share."""

    boxes: Boxes
    behind: np.ndarray
    exempt: np.ndarray | None
    empty: bool  # no other vehicle
    p: LatticeParams


def _base_cost(
    ep: np.ndarray,
    evel: np.ndarray,
    jerk2: np.ndarray,
    rows_T: np.ndarray,
    li: np.ndarray,
    mi: np.ndarray,
    decision: Decision,
    p: LatticeParams,
) -> np.ndarray:
    """Cost (C,) of candidates (li, mi) without the collision terms (reference gap aside)."""
    return _base_cost_to(ep, evel, jerk2, rows_T, li, mi, decision.ref_speed,
                         decision.target_d, p)  # fmt: skip


def _base_cost_to(
    ep: np.ndarray,
    evel: np.ndarray,
    jerk2: np.ndarray,
    rows_T: np.ndarray,
    li: np.ndarray,
    mi: np.ndarray,
    ref_speed: float | np.ndarray,
    target_d: float | np.ndarray,
    p: LatticeParams,
) -> np.ndarray:
    """:func:`_base_cost` for a reference speed and target line given as numbers or as
    columns (C, 1), one per candidate (Werling 2010's cost: efficiency, comfort = squared
    jerk, lateral offset, time; the paper's Section III.B weights)."""
    ev = evel[mi] - ref_speed
    el = ep[li] - target_d
    n_k = ep.shape[1]
    return (
        (p.w_efficiency / n_k) * np.einsum("ck,ck->c", ev, ev)
        + p.w_comfort * (jerk2[mi] + jerk2[li])
        + (p.w_lateral / n_k) * np.einsum("ck,ck->c", el, el)
        + p.w_time * rows_T[mi]
    )


def _check_candidates(
    ep: np.ndarray,
    evel: np.ndarray,
    li: np.ndarray,
    mi: np.ndarray,
    base: np.ndarray,
    must: np.ndarray,
    ctx: _CheckContext,
) -> tuple[np.ndarray, np.ndarray]:
    """Total cost (C,) (inf: collides or unchecked) and which candidates were checked.

    Collision checks go in order of the base cost (Werling 2010: check the cheapest
    first), by batches, until no unchecked candidate can beat the best feasible total
    (the collision terms only add to the base cost); ``must`` ones are always checked.
    """
    if li.size == 0 or ctx.empty:
        return _check_paths(None, base, must, ctx)
    cs, cd, csd = ep[mi], ep[li], evel[mi]
    return _check_paths(_Paths(cs, cd, csd, ego_extents(cs, cd, csd, evel[li], ctx.p)), base,
                        must, ctx)  # fmt: skip


class _Paths(NamedTuple):
    """The candidates' paths: longitudinal and lateral position and speed along the road
    (C, K), and the ego's box extents on them (:func:`ego_extents`)."""

    s: np.ndarray  # [m]
    d: np.ndarray  # [m]
    s_d: np.ndarray  # [m/s]
    ext: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # [m] x_lo, x_hi, y_lo, y_hi


def _check_paths(
    paths: _Paths | None, base: np.ndarray, must: np.ndarray, ctx: _CheckContext,
    near: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_check_candidates` on the gathered paths (None: no candidate, or no vehicle);
    ``near``: :func:`near_pairs` of the paths if known."""
    chk = _check_setup(paths, base, must, ctx, near)
    if not isinstance(chk, _Checking):  # (a NamedTuple is a tuple too)
        return chk
    return _check_loop(chk, base, ctx.p)


class _Checking(NamedTuple):
    """One plan call's collision checks once set up (:func:`_check_setup`)."""

    paths: _Paths
    pr: _Pairs  # the (sample, vehicle) pairs near the paths
    in_lane: np.ndarray | None  # (C, K) ego inside its lane, when vehicles start behind
    order: np.ndarray  # candidates by base cost, cheapest first
    batch: np.ndarray  # the first batch to check: the cheapest and the ``must`` ones


def _check_setup(
    paths: _Paths | None, base: np.ndarray, must: np.ndarray, ctx: _CheckContext,
    near: tuple[np.ndarray, np.ndarray] | None = None,
) -> _Checking | tuple[np.ndarray, np.ndarray]:
    """The pairs, order and first batch of the checks, or (total, checked) at once when
    there is nothing to check (no candidate, or no vehicle)."""
    p = ctx.p
    n_c = base.size
    if n_c == 0:
        return np.full(n_c, np.inf), np.zeros(n_c, dtype=bool)
    if ctx.empty or paths is None:  # nothing to collide with
        return base.copy(), np.ones(n_c, dtype=bool)
    kk, nn = near_pairs(ctx.boxes, paths.s, paths.d, paths.s_d, p) if near is None else near
    pr = make_pairs(ctx.boxes, kk, nn, ctx.behind, ctx.exempt)
    in_lane = ego_in_lane(paths.d, p) if pr.behind.size else None
    order = np.argsort(base, kind="stable")
    first = must.copy()
    first[order[: p.check_batch]] = True
    return _Checking(paths, pr, in_lane, order, first.nonzero()[0])


def _check_inputs_of(chk: _Checking, batch: np.ndarray
                    ) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray | None]:  # fmt: skip
    """The ego extents, speeds and lane flags of the candidates ``batch``."""
    ext, csd, in_lane = chk.paths.ext, chk.paths.s_d, chk.in_lane
    if batch.size == csd.shape[0]:  # all of them (often: few candidates): no copies
        return ext, csd, in_lane
    return (tuple(e[batch] for e in ext), csd[batch],
            None if in_lane is None else in_lane[batch])  # fmt: skip


def _check_loop(chk: _Checking, base: np.ndarray, p: LatticeParams,
                first_terms: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Total cost (inf: collides or unchecked) and which candidates were checked, by
    batches cheapest first (:func:`_check_candidates`); ``first_terms``: the collision
    terms of the first batch if known."""
    n_c = base.size
    total = np.full(n_c, np.inf)
    checked = np.zeros(n_c, dtype=bool)
    order, batch = chk.order, chk.batch
    size, best_total = p.check_batch, np.inf
    while batch.size:
        checked[batch] = True
        if first_terms is not None:
            col, risk, headway = first_terms
            first_terms = None
        else:
            ext, csd, in_lane = _check_inputs_of(chk, batch)
            col, risk, headway = collision_terms(ext, csd, in_lane, chk.pr, p)  # type: ignore[arg-type]
        total[batch] = np.where(col, np.inf, base[batch] + p.w_safety * risk
                                + p.w_headway * headway)  # fmt: skip
        best_total = min(best_total, float(total[batch].min()))
        rest = order[~checked[order]]  # unchecked, cheapest first
        if rest.size == 0 or base[rest[0]] >= best_total:
            break
        size *= 2
        batch = rest[:size]
    return total, checked


def overshoot(d: np.ndarray, d0: float | np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Largest distance [m] each lateral row ``d`` (rows x grid) goes past its end
    ``centre`` on the far side from the start ``d0`` (0 for a row starting on it)."""
    side = np.sign(centre - d0)
    return np.maximum((side[:, None] * (d - centre[:, None])).max(axis=1), 0.0)


def road_ok(d: np.ndarray, d0: float, p: LatticeParams) -> np.ndarray:
    """Which lateral rows ``d`` (rows x grid) keep the ego's body on the main road:
    its centre line within half a width of the road's edges at every grid time, or no
    farther over an edge than it starts (``d0``)."""
    lo = -0.5 * p.lane_width + 0.5 * p.ego_width
    hi = (p.lanes_count - 0.5) * p.lane_width - 0.5 * p.ego_width
    tol = p.tolerance
    return (d.min(axis=1) >= min(lo, d0) - tol) & (d.max(axis=1) <= max(hi, d0) + tol)


class _Setting(NamedTuple):
    """What the candidates of one plan call are sampled for and checked against."""

    centre: float  # [m] centre line of the current lane
    centres: np.ndarray  # [m] (Z,) lateral target lines: target and current lane centres
    lat_d: np.ndarray  # [m] (L,) lateral end positions (the centres plus offsets)
    others: Surroundings  # the surrounding vehicles without the ego's followers
    pred: tuple[np.ndarray, np.ndarray, np.ndarray]  # (pos, vel, acc) (K, N [+1] follow target)
    boxes: Boxes  # predicted boxes of the others
    ends: _EndStates  # longitudinal end states


class _Rows(NamedTuple):
    """Trajectory rows on the grid: lateral rows h * L + l first, then longitudinal rows
    n_lat + h * M + m (quintics m < Q, then quartics), then any braking profiles."""

    pos: np.ndarray  # [m] (R, K)
    vel: np.ndarray  # [m/s] (R, K)
    acc: np.ndarray  # [m/s^2] (R, K)
    jerk2: np.ndarray  # [m^2/s^5] (R,) integral of the squared jerk
    T: np.ndarray  # [s] (R,) horizon of each row
    n_h: int  # horizons
    n_l: int  # lateral rows per horizon
    n_m: int  # longitudinal rows per horizon

    @property
    def n_lat(self) -> int:
        """Number of lateral rows."""
        return self.n_h * self.n_l


def _start_states(state: FrenetState, p: LatticeParams) -> tuple[FrenetState, FrenetState]:
    """(state the candidates start from, state the emergency trajectory starts from)."""
    if state.s_d + min(state.s_dd, 0.0) * p.dt <= 1e-3:
        # at (or, braking, within one grid step of) standstill a braking command no longer
        # decelerates the car: it stops and stays (no polynomial from (v0, a0 < 0) would
        # keep v >= 0, so every candidate would break the dynamic limits)
        state = state._replace(s_d=max(state.s_d, 0.0), s_dd=max(state.s_dd, 0.0))
    actual = state  # the emergency trajectory starts from the real state
    if not -p.max_decel <= state.s_dd <= p.max_accel:
        # (during or after an emergency stop) the candidates start within the ordinary
        # limits -- braking less than the car does, so conservatively
        state = state._replace(s_dd=min(max(state.s_dd, -p.max_decel), p.max_accel))
    return state, actual


def _setting(
    state: FrenetState, decision: Decision, others: Surroundings, g: _Grid, p: LatticeParams
) -> _Setting:
    """Lateral targets, predictions of the others and the longitudinal end states."""
    centre = float(lane_index(state.d, p.lane_width)) * p.lane_width
    centres = np.array(sorted({float(decision.target_d), centre}))
    lat_d = np.array(sorted({c + o for c in centres.tolist() for o in p.lateral_offsets}))
    others = drop_followers(state, others, p)
    pred = _predict_all(others, decision, g.t)
    boxes = predict_boxes(others, g.t, p, pred[0][:, : others.x.size])
    ends = _longitudinal_targets(state, decision, others, pred, boxes, g.h_idx, centres, p)
    return _Setting(centre, centres, lat_d, others, pred, boxes, ends)


def _sample_rows(state: FrenetState, st: _Setting, g: _Grid) -> tuple[_Rows, np.ndarray]:
    """Werling's sampling: every lateral quintic and longitudinal quintic / quartic of every
    horizon, evaluated at once; returns the rows and their jerk (R, K)."""
    T, ends = g.T, st.ends
    n_h, n_l = T.size, st.lat_d.size
    n_q, n_v = ends.s1.shape[1], ends.vk_v.shape[1]
    n_m = n_q + n_v
    n_lat = n_h * n_l
    n_rows = n_lat + n_h * n_m
    coeffs = np.empty((n_rows, 6))
    rows_h = np.empty(n_rows, dtype=int)
    rows_h[:n_lat] = np.repeat(np.arange(n_h), n_l)
    rows_h[n_lat:] = np.repeat(np.arange(n_h), n_m)
    rows_T = T[rows_h]
    _quintic_into(coeffs[:n_lat], state.d, state.d_d, state.d_dd, np.tile(st.lat_d, n_h), 0.0,
                  0.0, rows_T[:n_lat])  # fmt: skip
    lon = coeffs[n_lat:].reshape(n_h, n_m, 6)
    if n_q:
        q = np.empty((n_h * n_q, 6))
        _quintic_into(q, state.s, state.s_d, state.s_dd, ends.s1.ravel(), ends.v1.ravel(),
                      ends.a1.ravel(), np.repeat(T, n_q))  # fmt: skip
        lon[:, :n_q] = q.reshape(n_h, n_q, 6)
    qa = np.empty((n_h * n_v, 6))
    _quartic_into(qa, state.s, state.s_d, state.s_dd, ends.vk_v.ravel(), np.repeat(T, n_v))
    lon[:, n_q:] = qa.reshape(n_h, n_v, 6)
    # longitudinal rows continue past T at their end acceleration until they stop; lateral
    # rows end with d' = d'' = 0 and so continue at constant d
    pos, vel, acc, jerk = _evaluate_rows(coeffs, rows_h, g)
    rows = _Rows(pos, vel, acc, _jerk2(coeffs, rows_T), rows_T, n_h, n_l, n_m)
    return rows, jerk


def _longitudinal_ok(
    rows: _Rows, jerk: np.ndarray, decision: Decision, p: LatticeParams
) -> np.ndarray:
    """Which longitudinal rows are within the dynamic limits (and, in stop mode, do not
    pass the stop position, a virtual wall)."""
    n_lat = rows.n_lat
    ok = dynamics_ok(rows.vel[n_lat:], rows.acc[n_lat:], jerk[n_lat:], p)
    if decision.stop_s is not None:
        ok &= rows.pos[n_lat:, -1] <= float(decision.stop_s) + p.tolerance
    return ok


def _combinations(rows: _Rows, lon_ok: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Candidates: every lateral row with every admissible longitudinal row of the same
    horizon, as row indices (li, mi); and the number of combinations (H * L * M)."""
    n_l, n_m, n_lat = rows.n_l, rows.n_m, rows.n_lat
    k = np.arange(rows.n_h * n_l * n_m)  # candidate k = (h * L + l) * M + m
    li = k // n_m  # lateral row h * L + l
    mi = n_lat + (k // (n_l * n_m)) * n_m + k % n_m  # longitudinal row
    pre = lon_ok[mi - n_lat].nonzero()[0]
    return li[pre], mi[pre], int(k.size)


def _calm_rows(rows: _Rows, p: LatticeParams) -> np.ndarray:
    """Lateral rows (n_lat,) (nearly) without lateral motion: they pass the combined check
    whatever the longitudinal profile, |a_lat| <= (|s'| |d''| + |d'| |s''|) / v, v >= floor."""
    return _calm(rows.vel[: rows.n_lat], rows.acc[: rows.n_lat], p)


def _calm(vel: np.ndarray, acc: np.ndarray, p: LatticeParams) -> np.ndarray:
    """:func:`_calm_rows` of lateral profiles (rows of vel, acc)."""
    vd = np.abs(vel).max(axis=1)
    ad = np.abs(acc).max(axis=1)
    fl = p.speed_floor
    cross = p.max_speed * ad + vd * max(p.max_accel, p.max_decel)
    return (cross <= min(p.max_lat_accel * fl, p.max_curvature * fl**3)) & (
        vd <= math.tan(p.max_heading) * fl
    )


def _keep_lateral_ok(
    rows: _Rows, li: np.ndarray, mi: np.ndarray, calm: np.ndarray, p: LatticeParams
) -> tuple[np.ndarray, np.ndarray]:
    """The candidates within the combined limits (lateral acceleration, curvature, heading)."""
    chk = (~calm[li]).nonzero()[0]
    if chk.size:
        v, a = rows.vel, rows.acc
        bad = chk[~lateral_dynamics_ok(v[mi[chk]], a[mi[chk]], v[li[chk]], a[li[chk]], p)]
        if bad.size:
            ok = np.ones(li.size, dtype=bool)
            ok[bad] = False
            li, mi = li[ok], mi[ok]
    return li, mi


def _keep_on_road(
    rows: _Rows, li: np.ndarray, mi: np.ndarray, d0: float, p: LatticeParams
) -> tuple[np.ndarray, np.ndarray]:
    """The candidates whose body stays on the road (or, already over an edge, goes no farther)."""
    road = road_ok(rows.pos[: rows.n_lat], d0, p)
    if not road.all():
        ok = road[li]
        li, mi = li[ok], mi[ok]
    return li, mi


def _check_context(
    state: FrenetState, decision: Decision, st: _Setting, p: LatticeParams
) -> _CheckContext:
    """Boxes, vehicles starting behind and the exempt reference vehicle for the checks."""
    others = st.others
    exempt = None
    if decision.follow is not None:  # the reference vehicle, recognised by its state
        f = decision.follow
        exempt = (np.abs(others.x - f.s) <= 1e-6) & (np.abs(others.vx - f.speed) <= 1e-6)
    return _CheckContext(st.boxes, starts_behind(state, others, p), exempt, others.x.size == 0, p)


def _polynomial_costs(
    rows: _Rows,
    li: np.ndarray,
    mi: np.ndarray,
    state: FrenetState,
    decision: Decision,
    st: _Setting,
    p: LatticeParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Cost of the candidates without the collision terms (all >= 0, added on top), and which
    follow the reference vehicle (the first len(follow_gap_offsets) quintic columns)."""
    n_lat = rows.n_lat
    base = _base_cost(rows.pos, rows.vel, rows.jerk2, rows.T, li, mi, decision, p)
    if p.w_overshoot > 0:
        base = base + p.w_overshoot * overshoot(rows.pos[:n_lat], state.d,
                                                np.tile(st.lat_d, rows.n_h))[li] ** 2  # fmt: skip
    is_follow = np.zeros(li.size, dtype=bool)
    if decision.follow is not None:
        s_ref_end = st.pred[0][-1, st.others.x.size] - decision.follow.gap
        base = base + p.w_gap * (rows.pos[mi, -1] - s_ref_end) ** 2
        is_follow = (mi - n_lat) % rows.n_m < len(p.follow_gap_offsets)
    return base, is_follow


def _braking_profiles(
    state: FrenetState, st: _Setting, t: np.ndarray, p: LatticeParams
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Jerk-limited constant-deceleration profiles (pos, vel, acc (B, K), jerk2 (B,)) for the
    vehicle ahead in the current lane (or a stop): to a stop and to its speed, at the fixed
    levels and the quickest profile (no hold: also a smooth stop from a crawl)."""
    v0 = max(state.s_d, 0.0)
    v_lead = float(st.ends.lead_v[int(np.argmin(np.abs(st.centres - st.centre)))])
    vt = np.array([0.0] if not 0.0 < v_lead < v0 - EPS else [0.0, v_lead])
    vt = vt[vt < v0 - EPS]
    lv = np.asarray(p.brake_levels, dtype=float) * p.max_decel
    decel = np.concatenate([np.tile(lv, vt.size), min_brake_decel(state, vt, p)])
    v_tgt = np.concatenate([np.repeat(vt, lv.size), vt])
    use = np.isfinite(decel).nonzero()[0]
    if not use.size:
        e = np.zeros((0, t.size))
        return e, e, e, np.zeros(0)
    bpos, bvel, bacc, bj2, bvalid = brake_profiles(state, v_tgt[use], decel[use], t, p)
    keep = np.asarray(bvalid).nonzero()[0]
    return bpos[keep], bvel[keep], bacc[keep], bj2[keep]


def _with_braking_rows(
    rows: _Rows, braking: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], p: LatticeParams
) -> _Rows:
    """The rows with the braking profiles appended (horizon: the longest)."""
    bpos, bvel, bacc, bj2 = braking
    return rows._replace(
        pos=np.concatenate([rows.pos, bpos]), vel=np.concatenate([rows.vel, bvel]),
        acc=np.concatenate([rows.acc, bacc]), jerk2=np.concatenate([rows.jerk2, bj2]),
        T=np.concatenate([rows.T, np.full(bpos.shape[0], p.t_max)]),
    )  # fmt: skip


class _Checked(NamedTuple):
    """Checked candidates (li, mi) of one stage, their total cost and the tallies."""

    rows: _Rows
    li: np.ndarray
    mi: np.ndarray
    total: np.ndarray  # (C,) inf: collides or unchecked
    is_follow: np.ndarray  # (C,) follows the reference vehicle
    n_cand: int  # candidates generated so far
    n_feasible: int
    n_collide: int  # collision-checked and colliding so far
    stage: str


def _braking_stage(
    prev: _Checked, state: FrenetState, decision: Decision, st: _Setting, calm: np.ndarray,
    ctx: _CheckContext, t: np.ndarray, p: LatticeParams,
) -> _Checked:  # fmt: skip
    """No polynomial is feasible: brake for the vehicle ahead, keeping to the current lane
    (as the emergency trajectory does)."""
    braking = _braking_profiles(state, st, t, p)
    n_b = braking[0].shape[0]
    if not n_b:
        return prev
    rows = _with_braking_rows(prev.rows, braking, p)
    l_cur = prev.rows.n_lat - rows.n_l + int(np.argmin(np.abs(st.lat_d - st.centre)))
    li = np.full(n_b, l_cur)
    mi = prev.rows.pos.shape[0] + np.arange(n_b)  # braking rows after the polynomial ones
    if not calm[l_cur]:
        ok = lateral_dynamics_ok(rows.vel[mi], rows.acc[mi], rows.vel[li], rows.acc[li], p)
        li, mi = li[ok], mi[ok]
    base = _base_cost(rows.pos, rows.vel, rows.jerk2, rows.T, li, mi, decision, p)
    total, _ = _check_candidates(rows.pos, rows.vel, li, mi, base,
                                 np.zeros(li.size, dtype=bool), ctx)  # fmt: skip
    n_feasible = int(np.isfinite(total).sum())
    return _Checked(rows, li, mi, total, np.zeros(li.size, dtype=bool), prev.n_cand + n_b,
                    n_feasible, prev.n_collide + li.size - n_feasible, "ok (braking)")  # fmt: skip


def _emergency_result(actual: FrenetState, res: _Checked, t: np.ndarray,
                      p: LatticeParams) -> PlanResult:  # fmt: skip
    """The explicit emergency stop in the current lane, flagged, with why nothing was feasible."""
    pos, vel, acc, d, d_d, d_dd = emergency_trajectory(actual, t, p)
    reason = (
        f"no feasible candidate: {res.n_cand - res.n_collide} of {res.n_cand} break the dynamic "
        f"limits, {res.n_collide} collide"
    )
    return PlanResult(t, pos, vel, acc, d, d_d, d_dd, float("inf"), True, reason, res.n_cand, 0,
                      False)  # fmt: skip


def _cheapest(res: _Checked, t: np.ndarray) -> PlanResult:
    """The cheapest feasible candidate as the plan."""
    follow_ok = bool(np.any(np.isfinite(res.total) & res.is_follow))
    best = int(np.argmin(res.total))
    lb, mb = res.li[best], res.mi[best]
    r = res.rows
    return PlanResult(t, r.pos[mb], r.vel[mb], r.acc[mb], r.pos[lb], r.vel[lb], r.acc[lb],
                      float(res.total[best]), False, res.stage, res.n_cand, res.n_feasible,
                      follow_ok)  # fmt: skip


def plan(
    state: FrenetState,
    decision: Decision,
    others: Surroundings,
    params: LatticeParams | None = None,
) -> PlanResult:
    """Plan the cheapest feasible trajectory (or an emergency stop) for one vehicle."""
    p = DEFAULT_PARAMS if params is None else params_or_default(params, LatticeParams)
    _check_inputs(state, decision, others, p)
    state, actual = _start_states(state, p)
    grid = _grid(tuple(p.horizons), float(p.dt))
    st = _setting(state, decision, others, grid, p)
    # sampling, then the checks that need no other vehicle
    rows, jerk = _sample_rows(state, st, grid)
    li, mi, n_cand = _combinations(rows, _longitudinal_ok(rows, jerk, decision, p))
    calm = _calm_rows(rows, p)
    li, mi = _keep_lateral_ok(rows, li, mi, calm, p)
    li, mi = _keep_on_road(rows, li, mi, state.d, p)
    # cost, then the collision checks, cheapest first
    ctx = _check_context(state, decision, st, p)
    base, is_follow = _polynomial_costs(rows, li, mi, state, decision, st, p)
    total, checked = _check_candidates(rows.pos, rows.vel, li, mi, base, is_follow, ctx)
    n_feasible = int(np.isfinite(total).sum())
    res = _Checked(rows, li, mi, total, is_follow, n_cand, n_feasible,
                   int(checked.sum()) - n_feasible, "ok")  # fmt: skip
    if res.n_feasible == 0:
        res = _braking_stage(res, state, decision, st, calm, ctx, grid.t, p)
    if res.n_feasible == 0:
        return _emergency_result(actual, res, grid.t, p)
    return _cheapest(res, grid.t)
