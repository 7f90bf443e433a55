"""Short-horizon prediction of every joint action's paths, all joint actions at once on arrays.

Time grid t_k = k dt, k = 0..K, K = horizon / dt.

* **CAV lateral** (per CAV and action, then gathered per joint action): a quintic from the
  CAV's lateral state (y, vy, ay) to the target lane centre with zero lateral speed and
  acceleration, as the lattice planner's lateral profiles; its duration is
  ``lane_change_time`` for a full lane width and shrinks with the remaining lateral distance
  (never below ``min_change_time``), then the CAV holds the centre.
* **CAV longitudinal**, the execution layer's following law, integrated jointly for all CAVs
  of every joint action (each CAV sees where the others of *that* joint action are):
  the CACC law of the LQR, a = k_gap (x_ref - x - d_target) + k_rel (v_ref - v), towards its
  reference (the nearest member ahead with the same target lane, within ``follow_range``),
  else IDM's free-road term towards ``cruise_speed``; capped by the same CACC law behind
  every other member ahead whose body overlaps its own laterally (members communicate, so
  5 m bumper gaps are safe) and by IDM's interaction term a (1 - (s*/s)^2) with the planner's
  following distance (jam ``idm_jam``, time gap ``idm_time_gap``) behind the nearest
  overlapping non-member; the smallest acceleration wins, clipped to the actuator limits.  Zero-order hold over each step (x += v dt + a dt^2 / 2), speeds >= 0.
* **Other vehicles**: constant velocity, except that a braking car (sensed ax < 0) keeps
  braking to standstill; laterally constant lateral speed, stopping at the centre of the lane
  it indicates (its target lane) and never past it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from grdf import libm
from grdf.errors import check_range
from grdf.game.actions import flat_actions
from grdf.game.communication import N_FIELDS
from grdf.game.view import F_AY, F_VY, F_Y, GameView, Others

__all__ = [
    "JointPrediction",
    "cacc_accel",
    "free_accel",
    "interaction_accel",
    "OthersPrediction",
    "PredictionParams",
    "lateral_paths",
    "predict_joint",
    "predict_joint_numpy",
    "predict_others",
    "references",
]

FloatArray = NDArray[np.float64]
FloatLike = FloatArray | float


@dataclass(frozen=True)
class PredictionParams:
    """Horizon, lane-change shape and following law of the game's prediction."""

    # [s] a few seconds (the paper gives none): one whole lane change (lane_change_time), so
    # the profits see the CAV settled in its new lane (with 3 s the body leaves its old lane
    # at 2.2 s and the gain of a change shows in the last 0.8 s only); long enough for a hard
    # brake ahead to close a gap, short enough for constant-velocity HDVs to hold
    horizon: float = 4.0
    # [s] prediction step, 6 steps: a car closing at 10 m/s moves 6.7 m per step, well inside
    # the ~18 m the gap rule keeps at 25 m/s, so no unsafe gap falls between two steps, and
    # the CACC law stays stable at this step (eigenvalues 0.62 and -0.18)
    dt: float = 2.0 / 3.0
    # [s] lateral duration of a full lane change: the planner's lane changes at 25 m/s settle
    # in 4-6 s; the shorter end makes the prediction enter the target lane no later than the car
    lane_change_time: float = 4.0
    min_change_time: float = 1.5  # [s] shortest lateral move (finishing a change, re-centring)
    d_target: float = 10.0  # [m] rear axle to rear axle behind the reference member (SPEC)
    k_gap: float = 1.0  # [1/s^2] LQR spacing gain (continuous LQR of Q = diag(1, 2), R = 1)
    k_rel: float = 2.0  # [1/s] LQR relative-speed gain (same design, grdf/control/lqr.py)
    follow_range: float = 60.0  # [m] a member further ahead is not a reference (2 x Eq. 20)
    cruise_speed: float = 25.0  # [m/s] speed of a CAV with a free road (execution default)
    idm_accel: float = 3.0  # [m/s^2] IDM a = the planner's max_accel
    idm_decel: float = 6.0  # [m/s^2] IDM b = the planner's max_decel
    idm_jam: float = 3.0  # [m] IDM s0 = the planner's obstacle_gap (bumper gap at standstill)
    idm_time_gap: float = 1.0  # [s] IDM T = the planner's obstacle_time_gap
    idm_delta: float = 4.0  # [-] IDM exponent (Treiber's, highway-env's)
    max_accel: float = 3.0  # [m/s^2] actuator limit (PlatoonConfig.max_accel)
    max_decel: float = 8.0  # [m/s^2] full braking (PlatoonConfig.max_decel)
    lat_margin: float = 0.3  # [m] bodies closer laterally than half-widths + this overlap

    def __post_init__(self) -> None:
        check_range("horizon", self.horizon, 0.5, 10.0)
        check_range("dt", self.dt, 0.05, self.horizon)
        check_range("lane_change_time", self.lane_change_time, 0.5, 15.0)
        check_range("min_change_time", self.min_change_time, 0.1, self.lane_change_time)
        check_range("d_target", self.d_target, 0.0, 100.0, low_open=True)
        for name in ("k_gap", "k_rel", "cruise_speed", "idm_accel", "idm_decel", "idm_delta",
                     "max_accel", "max_decel", "follow_range"):  # fmt: skip
            check_range(name, getattr(self, name), 0.0, 1000.0, low_open=True)
        # s0 > 0: with s0 = 0 IDM lets a stopped follower close to contact, which the game's
        # safety term counts as a collision (T = 0 is a valid, if aggressive, time gap)
        check_range("idm_jam", self.idm_jam, 0.0, 50.0, low_open=True)
        check_range("idm_time_gap", self.idm_time_gap, 0.0, 10.0)
        check_range("lat_margin", self.lat_margin, 0.0, 2.0)

    @property
    def steps(self) -> int:
        """Number of prediction steps K."""
        return int(round(self.horizon / self.dt))

    @property
    def times(self) -> FloatArray:
        """(K+1,) [s] the prediction grid t_0 = 0 .. t_K (read-only, cached per grid)."""
        return _grid(self.steps, float(self.dt))


@lru_cache(maxsize=64)
def _grid(steps: int, dt: float) -> FloatArray:
    """(steps+1,) read-only k dt."""
    t = np.arange(steps + 1, dtype=np.float64) * dt
    t.setflags(write=False)
    return t


def _const(v: float) -> FloatArray:
    """A read-only 0-d float64 array: a ufunc takes it faster than a Python float (same double)."""
    out = np.array(v, dtype=np.float64)
    out.setflags(write=False)
    return out


_HALF, _ZERO = _const(0.5), _const(0.0)
_Q3, _Q4, _Q5, _Q6, _Q7, _Q10, _QM15 = (_const(v) for v in (3.0, 4.0, 5.0, 6.0, 7.0, 10.0, -15.0))


def _quintic(d0: FloatArray, v0: FloatArray, a0: FloatArray, d1: FloatArray, T: FloatArray,
             t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Quintic from (d0, v0, a0) to (d1, 0, 0) in T, evaluated (position, speed) at t (held after T)."""
    T2, T3, T4 = T**2, libm.array_power(T, 3), libm.array_power(T, 4)
    h = d1 - d0 - v0 * T - _HALF * a0 * T2
    dv = -v0 - a0 * T
    da = -a0
    c3 = _Q10 * h / T3 - _Q4 * dv / T2 + _HALF * da / T
    c4 = _QM15 * h / T4 + _Q7 * dv / T3 - da / T2
    c5 = _Q6 * h / libm.array_power(T, 5) - _Q3 * dv / T4 + _HALF * da / T3
    tau = np.minimum(t, T)
    pos = d0 + tau * (v0 + tau * (_HALF * a0 + tau * (c3 + tau * (c4 + tau * c5))))  # Horner
    vel = v0 + tau * (a0 + tau * (_Q3 * c3 + tau * (_Q4 * c4 + tau * _Q5 * c5)))
    return np.asarray(pos, dtype=np.float64), np.asarray(np.where(t < T, vel, _ZERO), dtype=np.float64)


@lru_cache(maxsize=64)
def _lateral_layout(n: int, steps: int, dt: float) -> tuple[NDArray[np.int64], NDArray[np.int64],
                                                            FloatArray]:
    """Read-only (n, 3, K+1) layouts of :func:`lateral_paths`: flat indices of CAV i's y, vy
    and ay in the (n, 7) states (3, n, 3, K+1), of action (i, k) in an (n, 3) table, and the
    times.  Every operand of the quintic then has the full shape (a broadcasting ufunc costs
    several times a same-shape one on these small arrays)."""
    shape = (n, 3, steps + 1)
    field_idx = np.array([F_Y, F_VY, F_AY])[:, None, None, None]
    state = np.broadcast_to(np.arange(n)[:, None, None] * N_FIELDS + field_idx, (3, *shape)).copy()
    action = np.broadcast_to(np.arange(3 * n).reshape(n, 3, 1), shape).copy()
    times = np.broadcast_to(_grid(steps, dt), shape).copy()
    for a in (state, action, times):
        a.setflags(write=False)
    return state, action, times


def lateral_paths(view: GameView, target: NDArray[np.int64],
                  params: PredictionParams) -> tuple[FloatArray, FloatArray]:
    """(n, 3, K+1) lateral position and speed of every CAV for each of its 3 actions (one
    compiled loop, :func:`grdf.game.paths_kernel.lateral_loop`, when numba is there: the
    same doubles as :func:`lateral_paths_numpy`)."""
    from grdf import jit

    if not jit.JIT:
        return lateral_paths_numpy(view, target, params)
    from grdf.game.paths_kernel import lateral_loop

    t = _grid(params.steps, float(params.dt))
    return lateral_loop(np.ascontiguousarray(view.states, dtype=np.float64),
                        np.asarray(target, dtype=np.int64), (F_Y, F_VY, F_AY), t,
                        (float(view.lane_width), float(params.lane_change_time),
                         float(params.min_change_time)))


def lateral_paths_numpy(view: GameView, target: NDArray[np.int64],
                        params: PredictionParams) -> tuple[FloatArray, FloatArray]:
    """:func:`lateral_paths` in NumPy steps (its reference)."""
    state, action, t = _lateral_layout(target.shape[0], params.steps, float(params.dt))
    d0, v0, a0 = np.ascontiguousarray(view.states).reshape(-1).take(state)
    d1 = np.multiply(target, view.lane_width, dtype=np.float64).reshape(-1).take(action)
    frac = np.abs(d1 - d0) / view.lane_width
    T = np.minimum(np.maximum(params.lane_change_time * frac, params.min_change_time),
                   params.lane_change_time)
    return _quintic(d0, v0, a0, d1, T, t)


class OthersPrediction(NamedTuple):
    """(K+1, M) predicted x, y, vx, vy of the sensed vehicles."""

    x: FloatArray
    y: FloatArray
    vx: FloatArray
    vy: FloatArray


@lru_cache(maxsize=256)
def _over_steps(fields: int, steps: int, dt: float, m: int) -> tuple[NDArray[np.int64], FloatArray]:
    """Read-only (fields, K+1, m) flat indices repeating each row of a (fields, m) array over
    the steps, and the (K+1, m) times: same-shape operands for :func:`predict_others`."""
    idx = np.broadcast_to(np.arange(fields * m).reshape(fields, 1, m), (fields, steps + 1, m)).copy()
    t = np.broadcast_to(_grid(steps, dt)[:, None], (steps + 1, m)).copy()
    idx.setflags(write=False)
    t.setflags(write=False)
    return idx, t


def predict_others(others: Others, lane_width: float, params: PredictionParams) -> OthersPrediction:
    """Constant velocity, braking cars keep braking to a stop; lateral motion ends at the
    indicated lane's centre (module docstring).  One compiled loop
    (:func:`grdf.game.paths_kernel.others_loop`) when numba is there, the same doubles as
    :func:`predict_others_numpy`."""
    from grdf import jit

    if not jit.JIT or others.x.size == 0:
        return predict_others_numpy(others, lane_width, params)
    from grdf.game.paths_kernel import others_loop

    f = [np.asarray(a, dtype=np.float64) for a in (others.x, others.vx, others.ax, others.y,
                                                   others.vy)]
    out = others_loop((f[0], f[1], f[2], f[3], f[4]),
                      np.asarray(others.target_lane, dtype=np.int64), float(lane_width),
                      _grid(params.steps, float(params.dt)))
    return OthersPrediction(out[0], out[1], out[2], out[3])


def predict_others_numpy(others: Others, lane_width: float,
                         params: PredictionParams) -> OthersPrediction:
    """:func:`predict_others` in NumPy steps (its reference)."""
    m = others.x.size
    if m == 0:  # nobody sensed: (K+1, 0) tables
        empty = np.zeros((params.steps + 1, 0))
        return OthersPrediction(empty, empty.copy(), empty.copy(), empty.copy())
    b = np.minimum(others.ax, 0.0)  # only braking persists
    v0 = np.maximum(others.vx, 0.0)
    brake = b < 0.0
    t_stop = np.where(brake, v0 / np.where(brake, -b, 1.0), np.inf)
    centre = others.target_lane * lane_width
    y0, vy0 = others.y, others.vy
    idx, t = _over_steps(9, params.steps, float(params.dt), m)
    # (np.array of same-shape arrays: np.stack's copy without its Python wrapper)
    x0, v0, b, t_stop, y0, vy0, lo, hi, centre = np.array(
        (others.x, v0, b, t_stop, y0, vy0, np.minimum(y0, centre), np.maximum(y0, centre),
         centre)).take(idx)  # (K+1, M) each  # fmt: skip
    tau = np.minimum(t, t_stop)
    x = v0 * tau
    x += x0  # (x0 + v0 tau: operands commute)
    x += 0.5 * b * tau**2
    vx = b * tau
    vx += v0
    y = np.minimum(np.maximum(y0 + vy0 * t, lo), hi)
    moving = (y != y0) & (np.abs(y - centre) > 1e-9)
    return OthersPrediction(x, y, vx, np.where(moving, vy0, 0.0))


def references(x: FloatArray, lanes: NDArray[np.int64], follow_range: float) -> NDArray[np.int64]:
    """(A, n) member each CAV follows: nearest member ahead (x) with the same target lane
    within ``follow_range``, -1 for none.  ``x`` (n,) current positions, ``lanes`` (A, n)."""
    dx = x[None, :] - x[:, None]  # (n, n): member j ahead of i by dx[i, j]
    ahead = (dx > 0.0) & (dx <= follow_range)
    cand = (lanes[:, :, None] == lanes[:, None, :]) & ahead  # (A, n, n)
    j = np.where(cand, dx, np.inf).argmin(axis=2)
    return np.where(np.logical_or.reduce(cand, axis=2), j, -1)


class JointPrediction(NamedTuple):
    """Paths of every joint action (K+1, A, n) and what each CAV had ahead at each step."""

    x: FloatArray  # [m]
    y: FloatArray  # [m]
    vx: FloatArray  # [m/s]
    vy: FloatArray  # [m/s]
    gap: FloatArray  # [m] bumper gap to the nearest overlapping vehicle ahead (inf: none)
    closing: FloatArray  # [m/s] own speed minus that vehicle's
    front_member: NDArray[np.bool_]  # that vehicle is a platoon member
    reference: NDArray[np.int64]  # (A, n) reference member (-1 none)


@lru_cache(maxsize=16)
def _not_self(n: int) -> NDArray[np.bool_]:
    """(1, 1, n, n) read-only mask: False where a member would meet itself."""
    out = ~np.eye(n, dtype=bool)[None, None]
    out.setflags(write=False)
    return out


def _rows_of(table: FloatArray, flat: NDArray[np.int64]) -> FloatArray:
    """(K+1, A, n) per-action paths (n, 3, K+1) gathered per joint action (flat indices)."""
    n3, steps = table.shape[0] * table.shape[1], table.shape[2]
    return table.reshape(n3, steps).take(flat, axis=0).transpose(2, 0, 1)


def _overlap_tables(view: GameView, ys: FloatArray, others: OthersPrediction,
                    widths: FloatArray, p: PredictionParams
                    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Lateral body overlaps of every CAV of every row ``ys`` (K+1, A, n): with every other
    vehicle (K+1, A, n, M) and with every other member of the row (K+1, A, n, n)."""
    half = 0.5 * view.width
    over_o = np.abs(ys[..., None] - others.y[:, None, None, :]) < half + 0.5 * widths + p.lat_margin
    over_m = np.abs(ys[:, :, :, None] - ys[:, :, None, :]) < 2.0 * half + p.lat_margin
    over_m &= _not_self(view.x.size)
    return over_o, over_m


def cacc_accel(dx: FloatLike, dv: FloatLike, p: PredictionParams) -> FloatArray:
    """The LQR's CACC law: k_gap (rear-axle distance - d_target) + k_rel (v_front - v)."""
    return np.asarray(p.k_gap * (np.asarray(dx) - p.d_target) + p.k_rel * np.asarray(dv))


def free_accel(v: FloatLike, p: PredictionParams) -> FloatArray:
    """IDM's free-road term a (1 - (v / v_cruise)^delta)."""
    return np.asarray(p.idm_accel * (1.0 - libm.array_power(np.maximum(v, 0.0) / p.cruise_speed, p.idm_delta)))


def interaction_accel(v: FloatLike, gap: FloatLike, v_front: FloatLike,
                      p: PredictionParams) -> FloatArray:
    """IDM's interaction term a (1 - (s*/s)^2) behind a car at bumper ``gap`` (inf: none, a)."""
    s_star = p.idm_jam + np.maximum(
        v * p.idm_time_gap + v * (v - v_front) / (2.0 * np.sqrt(p.idm_accel * p.idm_decel)), 0.0)
    ratio = s_star / np.maximum(gap, 0.1)
    return np.asarray(p.idm_accel * (1.0 - ratio * ratio))


class _JointSetup(NamedTuple):
    """What the joint integration of :func:`predict_joint` looks up at every step."""

    others: OthersPrediction  # (K+1, M), a far stand-in when there is none
    # (K+1, A, n, M) x of every other vehicle where it overlaps the CAV laterally, else inf
    # (so x_o - x is the rear-axle distance exactly where it counts and inf elsewhere)
    x_over: FloatArray
    over_m: NDArray[np.bool_]  # (K+1, A, n, n) lateral overlap with every other member
    cap_m: NDArray[np.bool_]  # (K+1, A, n, n) over_m without each CAV's reference (the caps)
    any_over_o: list[bool]  # (K+1,) some CAV of some row overlaps some other vehicle
    any_cap: list[bool]  # (K+1,) cap_m has a True
    ref: NDArray[np.int64]  # (A, n) reference member, -1 none
    ref_flat: NDArray[np.int64]  # (A, n) flat index of [row, i, reference] in (A, n, n)
    has_ref: FloatArray  # (A, n) 1.0 with a reference
    base_o: NDArray[np.int64]  # (A, n) flat index of [row, i, 0] in (A, n, M)


def _joint_setup(view: GameView, ys: FloatArray, lanes: NDArray[np.int64],
                 others: OthersPrediction, p: PredictionParams) -> _JointSetup:
    """Overlaps and references of every row (``ys`` (K+1, A, n) the rows' lateral paths)."""
    a_rows, n = lanes.shape
    widths = np.asarray(view.others.width, dtype=np.float64)
    if others.x.shape[1] == 0:  # no other vehicle: one far ahead that never overlaps
        far = np.full((p.steps + 1, 1), 1e9)
        others, widths = OthersPrediction(far, far, far * 0.0, far * 0.0), np.zeros(1)
    over_o, over_m = _overlap_tables(view, ys, others, widths, p)
    x_over = np.where(over_o, others.x[:, None, None, :], np.inf)
    ref = references(view.x, lanes, p.follow_range)
    has_ref = ref >= 0
    ref_col = np.maximum(ref, 0)  # (ref = -1 is no member)
    cap_m = over_m & (ref[:, :, None] != np.arange(n))
    steps = p.steps + 1
    any_o = np.logical_or.reduce(over_o.reshape(steps, -1), axis=1).tolist()
    any_cap = np.logical_or.reduce(cap_m.reshape(steps, -1), axis=1).tolist()
    pair_base, other_base = _row_bases(a_rows, n, others.x.shape[1])
    return _JointSetup(others, x_over, over_m, cap_m, any_o, any_cap, ref, pair_base + ref_col,
                       has_ref.astype(np.float64), other_base)  # fmt: skip


@lru_cache(maxsize=256)
def _row_bases(a_rows: int, n: int, m: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(A, n) read-only flat indices of [row, i, 0] in (A, n, n) and in (A, n, M) arrays."""
    base = np.arange(a_rows * n, dtype=np.int64).reshape(a_rows, n)
    out = (base * n, base * m)
    for a in out:
        a.setflags(write=False)
    return out


class _Constants(NamedTuple):
    """The following law's constants as read-only 0-d float64 arrays: a ufunc takes a 0-d
    array operand for about 5k instructions and a Python float for about 7k (the value and
    every result are the same double)."""

    zero: FloatArray
    inf: FloatArray
    one: FloatArray
    d_target: FloatArray
    k_gap: FloatArray
    k_rel: FloatArray
    inv_cruise: FloatArray  # 1 / cruise_speed
    idm_accel: FloatArray
    idm_jam: FloatArray
    idm_time_gap: FloatArray
    c_int: FloatArray  # 1 / (2 sqrt(a b)), IDM's braking-interaction factor
    length: FloatArray  # [m] members' body length
    min_gap: FloatArray  # [m] 0.1, IDM's smallest bumper gap
    neg_max_decel: FloatArray
    max_accel: FloatArray
    dt: FloatArray
    half_dt: FloatArray


@lru_cache(maxsize=64)
def _constants(p: PredictionParams, length: float) -> _Constants:
    """The 0-d constants of :func:`_following` for one parameter set and body length."""
    values = (0.0, np.inf, 1.0, p.d_target, p.k_gap, p.k_rel, 1.0 / p.cruise_speed, p.idm_accel,
              p.idm_jam, p.idm_time_gap, 1.0 / (2.0 * math.sqrt(p.idm_accel * p.idm_decel)),
              length, 0.1, -p.max_decel, p.max_accel, p.dt, 0.5 * p.dt)  # fmt: skip
    out = []
    for v in values:
        a = np.array(v, dtype=np.float64)
        a.setflags(write=False)
        out.append(a)
    return _Constants(*out)


def _following(v: FloatArray, dx_m: FloatArray, k: int,
               other: tuple[FloatArray, FloatArray] | None, js: _JointSetup,
               p: PredictionParams, c: _Constants) -> FloatArray:
    """(A, n) acceleration of the following law (module docstring) at step k; ``other``: the
    (A, n) rear-axle distance (inf: none) and speed of the nearest other vehicle in the way,
    None when no CAV of any row overlaps another vehicle laterally at this step (then IDM's
    interaction term is a = idm_accel for all, as it is for an inf distance)."""
    # CACC (the LQR's law) to every member: its value at the reference is the goal, its
    # smallest over the other members in the way caps it.  In-place steps where the operands
    # commute (a + b and a b are b + a and b a, bit for bit): no temporary arrays
    spacing = dx_m - c.d_target
    if p.k_gap != 1.0:  # (1.0 * e is e, bit for bit: the default LQR gain skips a product)
        spacing *= c.k_gap
    cacc = v[:, None, :] - v[:, :, None]
    cacc *= c.k_rel
    cacc += spacing
    if p.idm_delta == 4.0:  # IDM's free-road term with delta = 4, without a power
        r = v * c.inv_cruise
        r *= r
        free = r * r
        np.subtract(c.one, free, free)
        free *= c.idm_accel
    else:
        free = free_accel(v, p)
    goal = cacc.reshape(-1).take(js.ref_flat)  # free + has_ref (CACC at the reference - free)
    goal -= free
    goal *= js.has_ref
    goal += free
    if js.any_cap[k]:  # (without caps the cap is inf, which leaves the goal as it is)
        cap = np.minimum.reduce(cacc, axis=2, initial=np.inf, where=js.cap_m[k] & (dx_m > c.zero))
        np.minimum(goal, cap, out=goal)
    if other is None:  # d_o = inf for every CAV, s* / inf = 0: the term is idm_accel
        np.minimum(goal, c.idm_accel, out=goal)
    else:  # IDM interaction behind the nearest other vehicle in the way (none: idm_accel)
        d_o, v_o = other
        q = v - v_o  # s* = jam + max(v (T + (v - v_o) / (2 sqrt(a b))), 0)
        q *= c.c_int
        q += c.idm_time_gap
        q *= v
        np.maximum(q, c.zero, out=q)
        q += c.idm_jam
        gap = d_o - c.length
        np.maximum(gap, c.min_gap, out=gap)
        q /= gap  # s* / s
        q *= q
        np.subtract(c.one, q, q)
        q *= c.idm_accel
        np.minimum(goal, q, out=goal)
    np.maximum(goal, c.neg_max_decel, out=goal)
    return np.minimum(goal, c.max_accel, out=goal)


@lru_cache(maxsize=64)
def _row_starts(k1: int, a_rows: int, n: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(K+1, A, n) read-only flat indices of [k, row, i, 0] in a (K+1, A, n, n) array and of
    [k, row, 0] in a (K+1, A, n) array."""
    base = np.arange(k1 * a_rows * n, dtype=np.int64).reshape(k1, a_rows, n)
    out = (base * n, base - base % n)
    for a in out:
        a.setflags(write=False)
    return out


def _nearest_members(xs: FloatArray, vs: FloatArray, over_m: NDArray[np.bool_]
                     ) -> tuple[FloatArray, FloatArray]:
    """(K+1, A, n) rear-axle distance to, and speed of, the nearest member in the way ahead
    (inf and an arbitrary speed when none), all steps at once."""
    dx = xs[:, :, None, :] - xs[:, :, :, None]  # [k, row, i, j]: member j ahead of i
    g = np.where(over_m & (dx > 0.0), dx, np.inf)
    j = g.argmin(axis=3)
    pair_start, row_start = _row_starts(*xs.shape)
    return g.reshape(-1).take(pair_start + j), vs.reshape(-1).take(row_start + j)


def predict_joint(
    view: GameView,
    codes: NDArray[np.integer],
    lanes: NDArray[np.int64],
    lat: tuple[FloatArray, FloatArray],
    others: OthersPrediction,
    params: PredictionParams,
) -> JointPrediction:
    """Predict every joint action in ``codes`` (A, n) with target ``lanes`` (A, n) (module
    docstring): :func:`predict_joint_numpy`'s steps compiled (:mod:`grdf.game.joint_kernel`,
    bit for bit the same doubles, about 11x faster) when numba is installed and IDM's
    exponent is 4, else those NumPy steps themselves."""
    from grdf import jit
    from grdf.game import joint_kernel

    if not jit.JIT or params.idm_delta != 4.0:
        return predict_joint_numpy(view, codes, lanes, lat, others, params)
    flat = flat_actions(np.asarray(codes))
    ys = np.ascontiguousarray(_rows_of(lat[0], flat))  # (K+1, A, n)
    half = 0.5 * float(view.width)
    o_half = half + 0.5 * np.asarray(view.others.width, dtype=np.float64)
    xs, vs, gap, close, front, ref = joint_kernel.joint_loop(
        ys, np.ascontiguousarray(lanes, dtype=np.int64), np.asarray(view.x, dtype=np.float64),
        np.maximum(view.vx, 0.0), np.ascontiguousarray(others.x), np.ascontiguousarray(others.y),
        np.ascontiguousarray(others.vx), o_half,
        joint_kernel.kernel_constants(params, half, float(view.length)), params.steps)
    return JointPrediction(xs, ys, vs, _rows_of(lat[1], flat), gap, close, front, ref)


def predict_joint_numpy(
    view: GameView,
    codes: NDArray[np.integer],
    lanes: NDArray[np.int64],
    lat: tuple[FloatArray, FloatArray],
    others: OthersPrediction,
    params: PredictionParams,
) -> JointPrediction:
    """:func:`predict_joint` in NumPy steps on whole arrays: the reference of its compiled
    loop, and its path without numba."""
    p = params
    flat = flat_actions(np.asarray(codes))
    ys = _rows_of(lat[0], flat)  # (K+1, A, n)
    js = _joint_setup(view, ys, lanes, others, p)
    xs = np.empty(ys.shape)
    vs = np.empty_like(xs)
    # no other vehicle in the way: distance inf (its speed never enters: see _following)
    d_o_all, v_o_all = np.full_like(xs, np.inf), np.zeros_like(xs)
    xs[0], vs[0] = view.x, np.maximum(view.vx, 0.0)
    c = _constants(p, float(view.length))
    for k in range(p.steps + 1):
        x, v = xs[k], vs[k]
        x3 = x[:, :, None]
        other = None
        if js.any_over_o[k]:  # (else: nobody in the way, d_o stays inf)
            dx_o = js.x_over[k] - x3  # (A, n, M) rear axles ahead (inf: no lateral overlap)
            g_o = np.where(dx_o > c.zero, dx_o, c.inf)
            # written in place; mode="clip" only spares take's buffering (the indices are valid)
            j_o = g_o.argmin(axis=2)  # (argmin and take: cheaper than a reduction)
            other = (g_o.reshape(-1).take(js.base_o + j_o, out=d_o_all[k], mode="clip"),
                     js.others.vx[k].take(j_o, out=v_o_all[k], mode="clip"))
        if k == p.steps:
            break
        a = _following(v, x[:, None, :] - x3, k, other, js, p, c)
        a *= c.dt
        v_new = np.maximum(np.add(v, a, vs[k + 1]), c.zero, out=vs[k + 1])
        # exact for constant a (a stop within dt: trapezoid)
        a = np.add(v, v_new, a)
        a *= c.half_dt
        np.add(x, a, xs[k + 1])
    d_m_all, v_m_all = _nearest_members(xs, vs, js.over_m)
    member_first = d_m_all <= d_o_all  # the nearest vehicle in the way is a member
    close = vs - np.where(member_first, v_m_all, v_o_all)
    return JointPrediction(xs, ys, vs, _rows_of(lat[1], flat), np.minimum(d_m_all, d_o_all) - view.length,
                           close, member_first & (d_m_all < np.inf), js.ref)  # fmt: skip
