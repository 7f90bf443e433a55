"""PID steering onto the planned lateral path (paper Section III.B).

The controller works in lateral acceleration, which makes its gains independent
of speed.  With e_la the lateral offset of the planned path from the point the
vehicle reaches after ``lookahead_time`` on its current heading, and e_psi the
heading error to the planned path there:

    a_y = d''_plan + kp e_la + ki integral(e_la) + kd v sin(e_psi)      (PID)

(the "D" term is the lateral-speed error, v sin(e_psi), taken from the heading
error to the path *now* rather than from a noisy numerical derivative).  For small errors the offset
e obeys e'' + (kd + kp t_la) e' + kp e = 0: the defaults (kp = 2 1/s^2,
kd = 1.8 1/s, t_la = 0.5 s) give omega_n = 1.41 rad/s with damping ~1.

The command is clipped to +-max_lat_accel and inverted through the kinematic
bicycle about the rear axle: y'' = a sin(psi) + v cos(psi) psi', so the yaw-rate
command is psi'_cmd = (a_y - a sin(psi)) / (v cos(psi)), and the front-wheel
angle is delta = atan(wheelbase * psi'_cmd / v).  Speeds are floored at
``speed_floor`` in these divisions.  Then the steering limit and the steering
rate limit apply.  Anti-windup: the integrator is frozen while the command
saturates (in either limit), the vehicle is slower than ``speed_floor`` or the
offset exceeds ``int_band`` (conditional integration: large transients such as
a lane change do not charge it), and it is clamped to +-int_limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from grdf import libm
from grdf.errors import check_range


@dataclass(frozen=True)
class PIDParams:
    """Gains and limits of the PID steering controller."""

    dt: float = 1.0 / 15.0  # [s] simulation step
    wheelbase: float = 3.0  # [m]
    kp: float = 2.0  # [1/s^2] on the look-ahead lateral offset
    ki: float = 0.2  # [1/s^3] on its integral
    kd: float = 1.8  # [1/s] on the lateral-speed (heading) error
    lookahead_time: float = 0.5  # [s]
    max_lat_accel: float = 4.0  # [m/s^2]
    max_steer: float = 0.5  # [rad] front-wheel angle limit
    max_steer_rate: float = 1.0  # [rad/s]
    int_limit: float = 2.0  # [m s] clamp of the offset integral
    int_band: float = 0.3  # [m] integrate only while |offset| is below this (conditional)
    speed_floor: float = 1.0  # [m/s] floor of v in the bicycle inversion

    def __post_init__(self) -> None:
        check_range("dt", self.dt, 0.0, 1.0, low_open=True)
        for name in ("wheelbase", "max_lat_accel", "max_steer_rate", "speed_floor"):
            check_range(name, getattr(self, name), 0.0, None, low_open=True)
        for name in ("kp", "ki", "kd", "lookahead_time", "int_limit", "int_band"):
            check_range(name, getattr(self, name), 0.0, None)
        check_range("max_steer", self.max_steer, 0.0, np.pi / 2, low_open=True, high_open=True)


class SteeringCommand(NamedTuple):
    """Steering output of :func:`pid_steering`, arrays (n,)."""

    steering: np.ndarray  # [rad] front-wheel angle to apply
    integral: np.ndarray  # [m s] updated integral of the look-ahead offset
    lat_accel_cmd: np.ndarray  # [m/s^2] lateral acceleration asked of the vehicle


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def lookahead_errors(
    y: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    d_ref: np.ndarray,
    heading_ref: np.ndarray,
    params: PIDParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Look-ahead lateral offset and heading error (n,) to the planned path.

    ``d_ref`` is the path's d at the look-ahead time, ``heading_ref`` its heading now.
    """
    y_la = np.asarray(y) + np.asarray(speed) * params.lookahead_time * np.sin(heading)
    return np.asarray(d_ref) - y_la, wrap_angle(np.asarray(heading_ref) - np.asarray(heading))


def steering_from_lat_accel(
    lat_accel: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    accel: np.ndarray,
    params: PIDParams,
) -> np.ndarray:
    """Front-wheel angle that yields the lateral acceleration (kinematic bicycle)."""
    v = np.maximum(np.asarray(speed, dtype=float), params.speed_floor)
    cos_h = np.maximum(np.cos(heading), 0.5)  # |heading| stays far below 60 deg on a highway
    yaw_rate = (np.asarray(lat_accel) - np.asarray(accel) * np.sin(heading)) / (v * cos_h)
    return libm.arctan(params.wheelbase * yaw_rate / v)


def pid_steering(
    y: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    accel: np.ndarray,
    steer_prev: np.ndarray,
    d_ref: np.ndarray,
    heading_ref: np.ndarray,
    lat_accel_ff: np.ndarray,
    integral: np.ndarray,
    params: PIDParams,
) -> SteeringCommand:
    """PID steering (vectorised over vehicles) onto the planned path.

    ``d_ref`` is the planned lateral position at the look-ahead time,
    ``heading_ref`` the planned heading and ``lat_accel_ff`` the planned d'' now
    (feed-forward).
    """
    e_d, e_psi = lookahead_errors(y, heading, speed, d_ref, heading_ref, params)
    v = np.maximum(np.asarray(speed, dtype=float), 0.0)
    a_raw = (
        np.asarray(lat_accel_ff)
        + params.kp * e_d
        + params.ki * np.asarray(integral)
        + params.kd * v * np.sin(e_psi)
    )
    a_y = np.clip(a_raw, -params.max_lat_accel, params.max_lat_accel)
    delta_raw = steering_from_lat_accel(a_y, heading, speed, accel, params)
    delta = np.clip(delta_raw, -params.max_steer, params.max_steer)
    step = params.max_steer_rate * params.dt
    prev = np.asarray(steer_prev, dtype=float)
    delta = np.clip(delta, prev - step, prev + step)
    saturated = (a_raw != a_y) | (np.abs(delta - delta_raw) > 1e-12)
    frozen = saturated | (v < params.speed_floor) | (np.abs(e_d) > params.int_band)
    new_int = np.where(frozen, integral, np.asarray(integral) + e_d * params.dt)
    new_int = np.clip(new_int, -params.int_limit, params.int_limit)
    return SteeringCommand(delta, new_int, a_y)
