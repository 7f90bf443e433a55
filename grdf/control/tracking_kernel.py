"""The execution layer's tracking step (``grdf.control.platoon._track_group``) as one
compiled loop.

:func:`track_rows` gives, per CAV row, what the NumPy steps of ``_track_numpy`` give: the
plan read at the row's time since planning (linear interpolation, held at the ends), the
LQR following or speed tracking with the plan's cap and the actuator limits (the platoon
front to back for command feed-forward), the speed-error integral's update, and the PID
steering with its limits and integral.  Every value is the same IEEE operation on the same
operands in the same order.  NumPy's element functions are copied exactly, signed zeros
included: ``np.maximum(a, b)`` and ``np.minimum(a, b)`` return ``b`` when the two are equal
(and NaN when either is), ``np.clip`` with scalar bounds returns ``x`` at a bound, with
array bounds ``min(max(x, lo), hi)`` in the maximum's and minimum's sense
(``tests/control/test_tracking_kernel.py`` checks these rules on NumPy itself).  ``sin``,
``cos``, ``atan`` and ``atan2`` are the C library's in both (the NumPy steps take ``atan``
and ``atan2`` from :mod:`grdf.libm`), and ``%`` is Python's float remainder, which is NumPy's.  There is no
sum, so every result is the same double (``benchmarks/loop_digest.py`` on whole episodes).
"""

from __future__ import annotations

import math

import numpy as np

from grdf.jit import compiled
from grdf.jit_rules import clamp as _clip_array
from grdf.jit_rules import clip_scalar as _clip_scalar
from grdf.jit_rules import maximum as _maximum
from grdf.jit_rules import minimum as _minimum

__all__ = ["track_rows"]

# the constants' order in ``c``
(DT, T_STEP, D_TARGET, HOLD_SPEED, MARGIN, MEASURED, K_TRACK0, K_TRACK1, K_FOLLOW0, K_FOLLOW1,
 LQR_DT, INT_LIMIT, DECEL, ACCEL, JERK, HARD_DECEL, HARD_ACCEL, HARD_JERK, LOOKAHEAD, KP, KI,
 KD, MAX_LAT, MAX_STEER, STEER_RATE, PID_DT, PID_INT_LIMIT, INT_BAND, SPEED_FLOOR,
 WHEELBASE) = range(30)
N_CONSTANTS = 30






@compiled
def _interp(values: np.ndarray, row: int, tau: float, t_step: float) -> float:
    """Row ``row`` of the (R, K) plan profile at ``tau`` (``_interp_rows``)."""
    k_n = values.shape[1]
    if k_n == 1:
        return values[row, 0]
    u = _minimum(_maximum(tau / t_step, 0.0), k_n - 1.0)
    k0 = min(int(u), k_n - 2)
    w = u - k0
    return values[row, k0] * (1.0 - w) + values[row, k0 + 1] * w


@compiled
def _limits(cmd: float, prev: float, decel: float, accel: float, jerk: float,
            dt: float) -> float:
    """``apply_actuator_limits``: the range, then the jerk over ``dt`` from ``prev``."""
    a = _clip_scalar(cmd, -decel, accel)
    p = _clip_scalar(prev, -decel, accel)
    step = jerk * dt
    return _clip_array(a, p - step, p + step)


@compiled
def _limited(cmd: float, prev: float, hard: bool, c: np.ndarray) -> float:
    """The actuator limits of full braking (``hard``) or the ordinary ones."""
    if hard:
        return _limits(cmd, prev, c[HARD_DECEL], c[HARD_ACCEL], c[HARD_JERK], c[LQR_DT])
    return _limits(cmd, prev, c[DECEL], c[ACCEL], c[JERK], c[LQR_DT])


@compiled
def _steering(y: float, psi: float, speed: float, accel: float, prev: float, d_ref: float,
              heading_ref: float, ff: float, integral: float, c: np.ndarray
              ) -> tuple[float, float]:  # fmt: skip
    """``pid_steering`` of one CAV: the wheel angle and the integral's new value."""
    y_la = y + speed * c[LOOKAHEAD] * math.sin(psi)
    e_d = d_ref - y_la
    e_psi = (heading_ref - psi + math.pi) % (2.0 * math.pi) - math.pi
    v = _maximum(speed, 0.0)
    a_raw = ff + c[KP] * e_d + c[KI] * integral + c[KD] * v * math.sin(e_psi)
    a_y = _clip_scalar(a_raw, -c[MAX_LAT], c[MAX_LAT])
    v_f = _maximum(speed, c[SPEED_FLOOR])
    cos_h = _maximum(math.cos(psi), 0.5)
    yaw_rate = (a_y - accel * math.sin(psi)) / (v_f * cos_h)
    delta_raw = math.atan(c[WHEELBASE] * yaw_rate / v_f)
    delta = _clip_scalar(delta_raw, -c[MAX_STEER], c[MAX_STEER])
    step = c[STEER_RATE] * c[PID_DT]
    delta = _clip_array(delta, prev - step, prev + step)
    saturated = (a_raw != a_y) or (abs(delta - delta_raw) > 1e-12)
    frozen = saturated or (v < c[SPEED_FLOOR]) or (abs(e_d) > c[INT_BAND])
    new_int = integral if frozen else integral + e_d * c[PID_DT]
    return delta, _clip_scalar(new_int, -c[PID_INT_LIMIT], c[PID_INT_LIMIT])


@compiled
def _reference_rows(plat: np.ndarray, r: np.ndarray, n: int) -> np.ndarray:
    """(R,) the position in its platoon of each row's reference CAV (-1: not a CAV)."""
    pos = np.full(plat.size, -1, dtype=np.int64)
    for row in range(plat.size):
        first = row - row % n
        for k in range(n):
            if r[row] == plat[first + k]:
                pos[row] = k
                break
    return pos


@compiled
def track_rows(plans: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
               state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                            np.ndarray],
               plat: np.ndarray, r: np.ndarray, flags: tuple[np.ndarray, np.ndarray,
                                                             np.ndarray],
               tau: np.ndarray, speed_int: np.ndarray, pid_int: np.ndarray, n: int,
               c: np.ndarray) -> np.ndarray:  # fmt: skip
    """(4, R): acceleration, wheel angle, speed-error integral and PID integral per row.

    ``plans`` the (R, K) profiles s_d, s_dd, d, d_d, d_dd; ``state`` the vehicles' x, y,
    heading, speed, accel, steering; ``plat`` / ``r`` each row's vehicle and reference
    (itself without one); ``flags`` valid, emergency, follow_ok per row; rows are platoons
    of ``n`` CAVs one after the other; ``c`` the constants in the order above.
    """
    s_d, s_dd, d, d_d, d_dd = plans
    x, y, heading, speed, accel_now, steering = state
    valid, emergency, follow_ok = flags
    dt, t_step = c[DT], c[T_STEP]
    hard_lim = -c[DECEL] - 1e-9
    pos = _reference_rows(plat, r, n)
    out = np.empty((4, plat.size))
    for row in range(plat.size):
        i, j, ok = plat[row], r[row], valid[row]
        v_plan = _interp(s_d, row, tau[row], t_step)
        a_plan = _interp(s_dd, row, tau[row] + 0.5 * dt, t_step)
        psi, spd = heading[i], speed[i]
        vx = spd * math.cos(psi)
        c_r = math.cos(heading[j])
        v_err = v_plan - vx
        a_track = a_plan - c[K_TRACK0] * v_err - c[K_TRACK1] * speed_int[row]
        if _interp(s_d, row, tau[row] + dt, t_step) <= 1e-3 and vx < c[HOLD_SPEED]:
            a_track = _minimum(a_track, -vx / dt)
        emg = emergency[row]
        cap = a_plan if emg else a_plan + c[MARGIN]
        if not ((not (ok and follow_ok[row])) or emg):
            cap = np.inf
        a_ff = accel_now[j] * c_r
        k = pos[row]
        if c[MEASURED] == 0.0 and ok and k >= 0 and k < row % n:  # the command of this step
            a_ff = out[0, row - row % n + k]
        if ok:
            gap_err = x[j] - x[i] - c[D_TARGET]
            rel_v = speed[j] * c_r - vx
            a_cmd = a_ff - c[K_FOLLOW0] * gap_err - c[K_FOLLOW1] * rel_v
        else:
            a_cmd = a_track
        hard = emg or (ok and a_ff < hard_lim)
        acc = _limited(_minimum(a_cmd, cap), accel_now[i], hard, c)
        out[0, row] = acc
        if ok:
            out[2, row] = 0.0
        else:
            inc = 0.0 if acc != a_track else v_err * c[LQR_DT]
            out[2, row] = _clip_scalar(speed_int[row] + inc, -c[INT_LIMIT], c[INT_LIMIT])
        d_la = _interp(d, row, tau[row] + c[LOOKAHEAD], t_step)
        heading_ref = math.atan2(_interp(d_d, row, tau[row], t_step), _maximum(v_plan, 0.0))
        out[1, row], out[3, row] = _steering(
            y[i], psi, spd, accel_now[i], steering[i], d_la, heading_ref,
            _interp(d_dd, row, tau[row], t_step), pid_int[row], c)
    return out
