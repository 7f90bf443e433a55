"""Werling et al. (2010) lattice planner in the road frame (paper Section III.B).

The road is straight, so the Frenet frame *is* the road frame: s = x (along the
road) and d = y (across it).  Candidates are built per horizon T:

* lateral: quintics from the current (d, d', d'') to a target centre line
  (the decision's target lane centre and the current lane centre, plus
  optional offsets) with d' = d'' = 0 at T;
* longitudinal: quartic *velocity keeping* to end speeds around the reference
  speed (and a full stop), quintic *following* of the decision's reference
  vehicle at s_lead(T) - gap, quintic *following* of the nearest vehicle ahead
  in the current and in the target lane (a time-gap distance, no cost on the
  gap: this is how the ego reacts to vehicles ahead) and, in stop mode, a
  quintic *stop* at the given s, which then also acts as a virtual wall that no
  longitudinal candidate may pass.

Every lateral candidate is combined with every longitudinal one of the same T.
All candidates are evaluated on one time grid up to the longest horizon (past
its own T a candidate continues at its end velocity), checked by the dynamic
stability checker and against predicted vehicles, and the cheapest feasible is
returned.  If none is feasible, an explicit emergency-braking trajectory is.

Approximations (all stated next to the code):
* Curvature and lateral acceleration are computed exactly from the Cartesian
  derivatives (straight road): kappa = (s' d'' - d' s'') / v^3 and
  a_lat = v^2 kappa, with v = |(s', d')| floored at ``speed_floor`` to guard
  the division at standstill (so at very low speed curvature is under-, not
  over-estimated; the heading check bounds sideways motion there).
* Other vehicles are predicted with constant longitudinal acceleration, speed
  clipped at >= 0 (they stop, never reverse), and constant lateral speed whose
  displacement is capped at ``lateral_prediction_cap`` (one lane change).
* Collision: axis-aligned bounding boxes of the oriented bodies (conservative:
  each contains its oriented rectangle) inflated by longitudinal/lateral margins.
* Vehicles behind the ego and overlapping it laterally at t = 0 (its followers
  in its own lane) are ignored: keeping clear of the ego is their job.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from grdf.errors import ConfigError, check_range
from grdf.planning.polynomials import evaluate, jerk_integral, quartic_coeffs, quintic_coeffs

_EPS = 1e-9


class FrenetState(NamedTuple):
    """Ego state in the road frame (s along, d across the road), of the rear axle."""

    s: float  # [m]
    s_d: float  # [m/s]
    s_dd: float  # [m/s^2]
    d: float  # [m]
    d_d: float  # [m/s]
    d_dd: float  # [m/s^2]


class FollowTarget(NamedTuple):
    """The reference vehicle to follow: rear-axle s, speed, accel and desired gap."""

    s: float  # [m] rear axle of the reference vehicle
    speed: float  # [m/s] along the road
    accel: float  # [m/s^2] along the road (communicated)
    gap: float  # [m] desired distance between rear axles (d_target)


class Decision(NamedTuple):
    """What the decision layer asks of one vehicle."""

    target_d: float  # [m] centre line to reach (target lane index * lane width)
    ref_speed: float  # [m/s] reference speed
    follow: FollowTarget | None = None  # reference vehicle, or None
    stop_s: float | None = None  # [m] stop with the rear axle here, or None


class Surroundings(NamedTuple):
    """Other vehicles as arrays (N,): rear-axle position, velocity, accel, size."""

    x: np.ndarray  # [m]
    y: np.ndarray  # [m]
    vx: np.ndarray  # [m/s]
    vy: np.ndarray  # [m/s]
    ax: np.ndarray  # [m/s^2] along the road
    length: np.ndarray  # [m]
    width: np.ndarray  # [m]

    @classmethod
    def empty(cls) -> Surroundings:
        """No other vehicles."""
        z = np.zeros(0)
        return cls(z, z, z, z, z, z, z)


class PlanResult(NamedTuple):
    """The chosen trajectory on the planner's time grid, and how it was chosen."""

    t: np.ndarray  # [s] (K,) from the planning instant
    s: np.ndarray  # [m]
    s_d: np.ndarray  # [m/s]
    s_dd: np.ndarray  # [m/s^2]
    d: np.ndarray  # [m]
    d_d: np.ndarray  # [m/s]
    d_dd: np.ndarray  # [m/s^2]
    cost: float  # [-] inf for the emergency trajectory
    emergency: bool  # no candidate was feasible
    reason: str  # "ok" or why the emergency trajectory was returned
    n_candidates: int  # [-]
    n_feasible: int  # [-]
    follow_feasible: bool  # a candidate following the decision's reference vehicle is feasible


@dataclass(frozen=True)
class LatticeParams:
    """Sampling, limits and cost weights of the lattice planner."""

    horizons: tuple[float, ...] = (2.0, 4.0, 6.0, 8.0)  # [s] candidate durations T
    dt: float = 0.2  # [s] time resolution of the candidate grid (< box overlap / closing speed)
    speed_offsets: tuple[float, ...] = (-6.0, -3.0, 0.0, 2.0)  # [m/s] end speeds around v_ref
    include_stop: bool = True  # add a velocity-keeping candidate to v = 0
    follow_gap_offsets: tuple[float, ...] = (-3.0, 0.0, 2.0)  # [m] + = closer than the gap
    lateral_offsets: tuple[float, ...] = (0.0,)  # [m] offsets around each target centre
    lane_width: float = 4.0  # [m]
    max_speed: float = 40.0  # [m/s]
    max_accel: float = 3.0  # [m/s^2]
    max_decel: float = 6.0  # [m/s^2] (positive number)
    max_jerk: float = 10.0  # [m/s^3] longitudinal
    max_lat_accel: float = 4.0  # [m/s^2]
    max_curvature: float = 0.18  # [1/m] ~ tan(0.5 rad) / 3 m wheelbase
    max_heading: float = 0.35  # [rad] heading relative to the road
    speed_floor: float = 1.0  # [m/s] floor of v in curvature / heading checks
    ego_length: float = 5.0  # [m]
    ego_width: float = 2.0  # [m]
    rear_overhang: float = 1.0  # [m] rear bumper to rear axle (all vehicles)
    margin_lon: float = 1.0  # [m] safety margin added to the boxes along the road
    margin_lat: float = 0.3  # [m] safety margin added across the road
    lateral_prediction_cap: float = 4.0  # [m] max predicted lateral displacement
    obstacle_gap: float = 3.0  # [m] bumper gap kept to a vehicle ahead (standstill)
    obstacle_time_gap: float = 1.0  # [s] plus this time gap at its speed
    w_efficiency: float = 1.0  # [s^2/m^2] mean squared speed error
    w_comfort: float = 0.1  # [s^5/m^2] integral of squared jerk (lon + lat)
    w_lateral: float = 2.0  # [1/m^2] mean squared offset from the target centre
    w_gap: float = 0.5  # [1/m^2] squared end gap error to the reference vehicle
    w_safety: float = 5.0  # [-] peak 1/(gap + 1 m) to vehicles in the corridor
    w_time: float = 0.1  # [1/s] horizon T
    tolerance: float = 1e-6  # [-] slack on every limit (rounding)

    def __post_init__(self) -> None:
        if len(self.horizons) == 0:
            raise ConfigError("horizons", self.horizons, "at least one horizon")
        for h in self.horizons:
            check_range("horizons", h, 0.0, 30.0, low_open=True)
        check_range("dt", self.dt, 0.0, min(self.horizons), low_open=True)
        for h in self.horizons:
            if abs(h / self.dt - round(h / self.dt)) > 1e-6:
                raise ConfigError("horizons", self.horizons, f"multiples of dt={self.dt}")
        if len(self.speed_offsets) == 0 or len(self.lateral_offsets) == 0:
            raise ConfigError("speed_offsets/lateral_offsets", (), "non-empty tuples")
        for name in (
            "lane_width", "max_speed", "max_accel", "max_decel", "max_jerk", "max_lat_accel",
            "max_curvature", "speed_floor", "ego_length", "ego_width",
        ):  # fmt: skip
            check_range(name, getattr(self, name), 0.0, None, low_open=True)
        check_range("max_heading", self.max_heading, 0.0, np.pi / 2, low_open=True, high_open=True)
        check_range("rear_overhang", self.rear_overhang, 0.0, self.ego_length)
        for name in (
            "margin_lon", "margin_lat", "lateral_prediction_cap", "obstacle_gap",
            "obstacle_time_gap", "w_efficiency", "w_comfort", "w_lateral", "w_gap",
            "w_safety", "w_time", "tolerance",
        ):  # fmt: skip
            check_range(name, getattr(self, name), 0.0, None)

    @property
    def t_max(self) -> float:
        """Longest horizon [s]."""
        return max(self.horizons)


_DEFAULT_PARAMS = LatticeParams()  # immutable (frozen) default


def time_grid(params: LatticeParams) -> np.ndarray:
    """Common time grid (K,) from 0 to the longest horizon, step ``params.dt``."""
    k = int(np.ceil(params.t_max / params.dt - 1e-9))
    return np.arange(k + 1) * params.dt


def predict_constant_accel(
    x: np.ndarray, vx: np.ndarray, ax: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, speeds and accelerations (K, N) with constant accel, speed clipped >= 0."""
    v0 = np.maximum(vx, 0.0)[None, :]
    a = np.asarray(ax, dtype=float)[None, :]
    # time at which a braking vehicle stops; it then stays put (no reversing)
    t_stop = np.where(a < 0.0, v0 / np.maximum(-a, _EPS), np.inf)
    te = np.minimum(t[:, None], t_stop)
    pos = x[None, :] + v0 * te + 0.5 * a * te * te
    vel = np.maximum(v0 + a * te, 0.0)
    acc = np.where(t[:, None] < t_stop, a, 0.0)
    return pos, vel, acc


def _drop_followers(state: FrenetState, others: Surroundings, p: LatticeParams) -> Surroundings:
    """Drop vehicles behind the ego that overlap it laterally now (its own followers)."""
    front_o = others.x - p.rear_overhang + others.length
    behind = front_o < state.s - p.rear_overhang
    lat_overlap = np.abs(others.y - state.d) < 0.5 * (others.width + p.ego_width) + p.margin_lat
    keep = np.flatnonzero(~(behind & lat_overlap))
    return Surroundings(*(np.asarray(a, dtype=float)[keep] for a in others))


class Boxes(NamedTuple):
    """Predicted axis-aligned bounding boxes of N vehicles on K time samples."""

    cx: np.ndarray  # [m] (K, N) centre along the road
    cy: np.ndarray  # [m] (K, N) centre across the road
    hx: np.ndarray  # [m] (N,) half extent along the road
    hy: np.ndarray  # [m] (N,) half extent across the road

    def select(self, idx: np.ndarray) -> Boxes:
        """The boxes of the vehicles idx."""
        return Boxes(self.cx[:, idx], self.cy[:, idx], self.hx[idx], self.hy[idx])


def predict_boxes(
    others: Surroundings, t: np.ndarray, p: LatticeParams, x_pred: np.ndarray | None = None
) -> Boxes:
    """Predict the other vehicles' boxes (constant accel, capped lateral drift)."""
    if x_pred is None:
        x_pred = predict_constant_accel(others.x, others.vx, others.ax, t)[0]
    cap = p.lateral_prediction_cap
    oy = others.y[None, :] + np.clip(others.vy[None, :] * t[:, None], -cap, cap)
    sp = np.hypot(others.vx, others.vy)
    moving = sp > _EPS
    co = np.where(moving, others.vx / np.where(moving, sp, 1.0), 1.0)
    so = np.where(moving, others.vy / np.where(moving, sp, 1.0), 0.0)
    off = 0.5 * others.length - p.rear_overhang  # rear axle -> body centre
    hx, hy = _half_extents(others.length, others.width, co, so)
    return Boxes(x_pred + off * co, oy + off * so, hx, hy)


def _near_envelope(boxes: Boxes, s: np.ndarray, d: np.ndarray, p: LatticeParams) -> np.ndarray:
    """Indices of vehicles touching the envelope (over all candidates) of the ego paths."""
    # rotation-invariant bound of the ego body around its rear axle, plus the margins
    reach = abs(0.5 * p.ego_length - p.rear_overhang) + 0.5 * np.hypot(p.ego_length, p.ego_width)
    pad_x, pad_y = reach + p.margin_lon, reach + p.margin_lat
    lo_x, hi_x = s.min(axis=0) - pad_x, s.max(axis=0) + pad_x  # (K,)
    lo_y, hi_y = d.min(axis=0) - pad_y, d.max(axis=0) + pad_y
    hit = (boxes.cx + boxes.hx > lo_x[:, None]) & (boxes.cx - boxes.hx < hi_x[:, None])
    hit &= (boxes.cy + boxes.hy > lo_y[:, None]) & (boxes.cy - boxes.hy < hi_y[:, None])
    return np.flatnonzero(hit.any(axis=0))


class _EndStates(NamedTuple):
    """Longitudinal end states, rows = horizons: quartic (v1) and quintic (s1, v1, a1)."""

    vk_v: np.ndarray  # [m/s] (H, Q) velocity keeping end speeds (end accel 0)
    s1: np.ndarray  # [m] (H, P) quintic end positions
    v1: np.ndarray  # [m/s] (H, P)
    a1: np.ndarray  # [m/s^2] (H, P)


def _longitudinal_targets(
    state: FrenetState,
    decision: Decision,
    others: Surroundings,
    pred: tuple[np.ndarray, np.ndarray, np.ndarray],
    h_idx: np.ndarray,
    centres: np.ndarray,
    p: LatticeParams,
) -> _EndStates:
    """End states of velocity keeping, following, lane-leader following and stopping.

    ``pred`` holds the predicted (pos, vel, acc) on the grid of the N others and,
    in a last column, of the decision's follow target (if any); ``h_idx`` are the
    grid indices of the horizons.
    """
    n_h = h_idx.size
    # velocity keeping (quartic): end speeds around the reference, the current speed, a stop
    v_end = {min(max(decision.ref_speed + o, 0.0), p.max_speed) for o in p.speed_offsets}
    v_end.add(min(max(state.s_d, 0.0), p.max_speed))
    if p.include_stop:
        v_end.add(0.0)
    vk_v = np.tile(np.array(sorted(v_end)), (n_h, 1))
    pos, vel, acc = (a[h_idx] for a in pred)  # (H, N [+1])
    n = others.x.size
    s1: list[np.ndarray] = []
    v1: list[np.ndarray] = []
    a1: list[np.ndarray] = []
    if decision.follow is not None:
        # quintic following of the reference vehicle: s_lead(T) - gap (+ offsets)
        offs = np.asarray(p.follow_gap_offsets)[None, :]
        s1.append(pos[:, n : n + 1] - decision.follow.gap + offs)
        v1.append(np.repeat(vel[:, n : n + 1], offs.size, axis=1))
        a1.append(np.repeat(acc[:, n : n + 1], offs.size, axis=1))
    if n:
        # nearest vehicle ahead in each lateral target's lane: follow at a time gap
        in_lane = np.abs(others.y[None, :] - centres[:, None]) < 0.5 * p.lane_width
        dist = np.where(in_lane & (others.x > state.s)[None, :], others.x - state.s, np.inf)
        idx = dist.argmin(axis=1)
        idx = idx[np.isfinite(dist[np.arange(idx.size), idx])]
        if idx.size:
            pv = vel[:, idx]
            s1.append(pos[:, idx] - p.ego_length - p.obstacle_gap - p.obstacle_time_gap * pv)
            v1.append(pv)
            a1.append(acc[:, idx])
    if decision.stop_s is not None:
        s1.append(np.full((n_h, 1), float(decision.stop_s)))
        v1.append(np.zeros((n_h, 1)))
        a1.append(np.zeros((n_h, 1)))
    if not s1:
        z = np.zeros((n_h, 0))
        return _EndStates(vk_v, z, z, z)
    if len(s1) == 1:
        return _EndStates(vk_v, s1[0], v1[0], a1[0])
    return _EndStates(vk_v, *(np.concatenate(z, axis=1) for z in (s1, v1, a1)))


def _dynamics_ok(
    lon_v: np.ndarray, lon_a: np.ndarray, lon_j: np.ndarray, p: LatticeParams
) -> np.ndarray:
    """Longitudinal part of the stability checker: speed, accel, jerk limits, (M,)."""
    tol = p.tolerance
    ok = (lon_v >= -tol) & (lon_v <= p.max_speed + tol)
    ok &= (lon_a <= p.max_accel + tol) & (lon_a >= -p.max_decel - tol)
    ok &= np.abs(lon_j) <= p.max_jerk + tol
    return np.asarray(ok.all(axis=1))


def _lateral_dynamics_ok(
    s_d: np.ndarray, s_dd: np.ndarray, d_d: np.ndarray, d_dd: np.ndarray, p: LatticeParams
) -> np.ndarray:
    """Combined part of the checker: curvature, lateral accel and heading, (C,)."""
    v = np.maximum(np.hypot(s_d, d_d), p.speed_floor)
    cross = s_d * d_dd - d_d * s_dd
    kappa = cross / (v * v * v)  # exact curvature of the Cartesian path (straight road)
    a_lat = cross / v  # = v^2 kappa, centripetal acceleration
    heading_ok = np.abs(d_d) <= np.tan(p.max_heading) * np.maximum(s_d, p.speed_floor)
    ok = (np.abs(kappa) <= p.max_curvature + p.tolerance) & heading_ok
    ok &= np.abs(a_lat) <= p.max_lat_accel + p.tolerance
    return np.asarray(ok.all(axis=1))


def _half_extents(
    length: np.ndarray | float, width: np.ndarray | float, c: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Half extents (x, y) of the axis-aligned box around an oriented rectangle."""
    ac, as_ = np.abs(c), np.abs(s)
    return 0.5 * length * ac + 0.5 * width * as_, 0.5 * length * as_ + 0.5 * width * ac


def check_collisions(
    s: np.ndarray,
    d: np.ndarray,
    s_d: np.ndarray,
    d_d: np.ndarray,
    boxes: Boxes,
    p: LatticeParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Collision flag (C,) and safety cost (C,) of ego paths (C, K) against predicted boxes."""
    n_c = s.shape[0]
    if boxes.hx.size == 0 or n_c == 0:
        return np.zeros(n_c, dtype=bool), np.zeros(n_c)
    # ego heading from the path tangent, speed floored as in the checker (standstill: ~0)
    s_f = np.maximum(s_d, p.speed_floor)
    hyp = np.hypot(s_f, d_d)
    ce, se = s_f / hyp, d_d / hyp
    off = 0.5 * p.ego_length - p.rear_overhang  # rear axle -> body centre
    hxe, hye = _half_extents(p.ego_length, p.ego_width, ce, se)
    dx = boxes.cx[None, :, :] - (s + off * ce)[:, :, None]  # (C, K, N)
    sep_x = np.abs(dx)
    sep_x -= hxe[:, :, None] + boxes.hx  # bumper-to-bumper gap along the road
    dy = np.abs(boxes.cy[None, :, :] - (d + off * se)[:, :, None])
    lat_close = dy < hye[:, :, None] + (boxes.hy + p.margin_lat)
    gap = np.where(lat_close, sep_x, np.inf)
    collide = gap.min(axis=(1, 2)) < p.margin_lon
    # safety: peak 1 / (gap + 1 m) to vehicles ahead in the ego's corridor
    gap_ahead = np.where(dx > 0.0, gap, np.inf).min(axis=(1, 2))
    return collide, 1.0 / (np.maximum(gap_ahead, 0.0) + 1.0)


def emergency_trajectory(
    state: FrenetState, t: np.ndarray, p: LatticeParams
) -> tuple[np.ndarray, ...]:
    """Max braking (jerk-limited) to a stop and a quintic back to the lane centre."""
    dt = np.diff(t, prepend=t[0])
    a0 = float(np.clip(state.s_dd, -p.max_decel, p.max_accel))
    acc = np.maximum(a0 - p.max_jerk * t, -p.max_decel)
    vel = max(state.s_d, 0.0) + np.cumsum(0.5 * (acc + np.roll(acc, 1)) * dt)
    stopped = vel <= 0.0
    vel = np.maximum(vel, 0.0)
    acc = np.where(stopped, 0.0, acc)
    pos = state.s + np.cumsum(0.5 * (vel + np.roll(vel, 1)) * dt)
    centre = np.round(state.d / p.lane_width) * p.lane_width
    c = quintic_coeffs(state.d, state.d_d, state.d_dd, centre, 0.0, 0.0, p.t_max)
    lat = evaluate(c, t, p.t_max)
    return pos, vel, acc, lat.p[0], lat.v[0], lat.a[0]


def _check_inputs(state: FrenetState, decision: Decision, others: Surroundings) -> None:
    """Raise :class:`ConfigError` on non-finite inputs (they would leak NaN)."""
    if not all(math.isfinite(v) for v in state):
        raise ConfigError("state", state, "finite numbers")
    if not (math.isfinite(decision.target_d) and math.isfinite(decision.ref_speed)):
        raise ConfigError("decision", decision, "finite target_d and ref_speed")
    if decision.follow is not None and not all(math.isfinite(v) for v in decision.follow):
        raise ConfigError("decision.follow", decision.follow, "finite numbers")
    if decision.stop_s is not None and not math.isfinite(decision.stop_s):
        raise ConfigError("decision.stop_s", decision.stop_s, "a finite number or None")
    lengths = {np.shape(a) for a in others}
    if len(lengths) != 1 or len(next(iter(lengths))) != 1:
        raise ConfigError("others", sorted(lengths), "1-D arrays of one length")
    if not np.isfinite(np.concatenate(others)).all():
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


def plan(
    state: FrenetState,
    decision: Decision,
    others: Surroundings,
    params: LatticeParams | None = None,
) -> PlanResult:
    """Plan the cheapest feasible trajectory (or an emergency stop) for one vehicle."""
    p = params if params is not None else _DEFAULT_PARAMS
    _check_inputs(state, decision, others)
    if state.s_d <= 1e-3:  # at standstill a braking command no longer decelerates the car
        state = state._replace(s_d=max(state.s_d, 0.0), s_dd=max(state.s_dd, 0.0))
    t = time_grid(p)
    T = np.asarray(p.horizons, dtype=float)
    h_grid = np.rint(T / p.dt).astype(int)  # grid index of each horizon
    centre = round(state.d / p.lane_width) * p.lane_width
    centres = np.array(sorted({float(decision.target_d), centre}))
    lat_d = np.array(sorted({c + o for c in centres.tolist() for o in p.lateral_offsets}))
    others = _drop_followers(state, others, p)
    n_o = others.x.size
    pred = _predict_all(others, decision, t)
    ends = _longitudinal_targets(state, decision, others, pred, h_grid, centres, p)

    # --- all polynomials at once; rows: lateral (h, l), quintic lon (h, q), quartic lon (h, v)
    n_h, n_l = T.size, lat_d.size
    n_q, n_v = ends.s1.shape[1], ends.vk_v.shape[1]
    n_m = n_q + n_v
    n_lat = n_h * n_l
    n_q_rows = n_h * n_q
    start = np.empty((3, n_lat + n_q_rows))  # start (p, p', p'') of every quintic
    start[:, :n_lat] = np.array([state.d, state.d_d, state.d_dd])[:, None]
    start[:, n_lat:] = np.array([state.s, state.s_d, state.s_dd])[:, None]
    end = np.zeros((3, n_lat + n_q_rows))  # lateral ends: (d_target, 0, 0)
    end[0, :n_lat] = np.tile(lat_d, n_h)
    end[:, n_lat:] = np.stack([ends.s1.ravel(), ends.v1.ravel(), ends.a1.ravel()])
    quin = quintic_coeffs(
        start[0], start[1], start[2], end[0], end[1], end[2],
        np.concatenate([np.repeat(T, n_l), np.repeat(T, n_q)]),
    )  # fmt: skip
    quart = quartic_coeffs(
        state.s, state.s_d, state.s_dd, ends.vk_v.ravel(), 0.0, np.repeat(T, n_v)
    )
    # longitudinal rows h * M + m: quintics (m < Q) then quartics
    lon_c = np.concatenate(
        [quin[n_lat:].reshape(n_h, n_q, 6), quart.reshape(n_h, n_v, 6)], axis=1
    ).reshape(n_h * n_m, 6)
    coeffs = np.concatenate([quin[:n_lat], lon_c])
    rows_T = np.concatenate([np.repeat(T, n_l), np.repeat(T, n_m)])
    # longitudinal rows continue past T at their end acceleration until they stop; lateral
    # rows end with d' = d'' = 0 and so continue at constant d
    ev = evaluate(coeffs, t, rows_T, stop_at_zero=True)
    jerk2 = jerk_integral(coeffs, rows_T)
    lon_ok = _dynamics_ok(ev.v[n_lat:], ev.a[n_lat:], ev.j[n_lat:], p)
    if decision.stop_s is not None:  # stop mode: the stop position is a virtual wall
        lon_ok &= ev.p[n_lat:, -1] <= float(decision.stop_s) + p.tolerance

    # --- combine lateral x longitudinal of the same horizon: C = H * L * M
    n_cand = n_h * n_l * n_m
    k = np.arange(n_cand)  # candidate k = (h * L + l) * M + m
    li = k // n_m  # lateral row h * L + l
    mi = n_lat + (k // (n_l * n_m)) * n_m + k % n_m  # longitudinal row
    pre = np.flatnonzero(lon_ok[mi - n_lat])
    li, mi = li[pre], mi[pre]
    ok = _lateral_dynamics_ok(ev.v[mi], ev.a[mi], ev.v[li], ev.a[li], p)
    li, mi = li[ok], mi[ok]
    cs, cd = ev.p[mi], ev.p[li]
    boxes = predict_boxes(others, t, p, pred[0][:, :n_o])
    if li.size:
        boxes = boxes.select(_near_envelope(boxes, cs, cd, p))
    collide, risk = check_collisions(cs, cd, ev.v[mi], ev.v[li], boxes, p)
    free = ~collide
    n_feasible = int(free.sum())
    if n_feasible == 0:
        pos, vel, acc, d, d_d, d_dd = emergency_trajectory(state, t, p)
        reason = (
            f"no feasible candidate: {n_cand - li.size} of {n_cand} break the dynamic "
            f"limits, {int(collide.sum())} collide"
        )
        return PlanResult(
            t, pos, vel, acc, d, d_d, d_dd, float("inf"), True, reason, n_cand, 0, False
        )
    lf, mf = li[free], mi[free]

    # --- cost of the feasible candidates
    cost = (
        p.w_efficiency * np.mean((ev.v[mf] - decision.ref_speed) ** 2, axis=1)
        + p.w_comfort * (jerk2[mf] + jerk2[lf])
        + p.w_lateral * np.mean((ev.p[lf] - decision.target_d) ** 2, axis=1)
        + p.w_safety * risk[free]
        + p.w_time * rows_T[mf]
    )
    follow_ok = False
    if decision.follow is not None:
        s_ref_end = pred[0][-1, n_o] - decision.follow.gap
        cost = cost + p.w_gap * (ev.p[mf, -1] - s_ref_end) ** 2
        # the first len(follow_gap_offsets) quintic columns follow the reference vehicle
        follow_ok = bool(np.any((mf - n_lat) % n_m < len(p.follow_gap_offsets)))
    best = int(np.argmin(cost))
    lb, mb = lf[best], mf[best]
    return PlanResult(
        t,
        ev.p[mb],
        ev.v[mb],
        ev.a[mb],
        ev.p[lb],
        ev.v[lb],
        ev.a[lb],
        float(cost[best]),
        False,
        "ok",
        n_cand,
        n_feasible,
        follow_ok,
    )
