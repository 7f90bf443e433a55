"""Intelligent Driver Model, vectorised over vehicles (highway-env's formulas).

highway-env's ``IDMVehicle.acceleration`` measures the distance between the two
vehicles' reference points and wants ``DISTANCE_WANTED = 5 m + LENGTH``.  grdf
writes the same thing as ``d0 = s0 + (L_ego + L_front) / 2`` so that it stays a
bumper-to-bumper jam distance of ``s0`` when lengths differ; with 5 m cars the two
are identical.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

NOT_ZERO_EPS = 1e-2  # highway-env utils.not_zero


class IDMParams(NamedTuple):
    """Per-vehicle IDM parameters (arrays of one shape, or scalars)."""

    comfort_acc_max: np.ndarray  # [m/s^2] a
    comfort_acc_min: np.ndarray  # [m/s^2] -b (negative)
    jam_distance: np.ndarray  # [m] s0, bumper to bumper
    time_headway: np.ndarray  # [s] T
    delta: np.ndarray  # [-]


def clamp(x: np.ndarray, lo: float | np.ndarray, hi: float | np.ndarray) -> np.ndarray:
    """min(max(x, lo), hi): ``np.clip`` without its dispatch overhead on small arrays."""
    return np.minimum(np.maximum(x, lo), hi)


def desired_gap(
    speed: np.ndarray,
    dv: np.ndarray,
    length_ego: np.ndarray,
    length_front: np.ndarray,
    p: IDMParams,
) -> np.ndarray:
    """IDM desired distance d* between reference points [m].

    d* = s0 + (L_e + L_f)/2 + v T + v dv / (2 sqrt(a b)), with dv the closing speed
    (ego minus front, projected on the ego's direction).
    """
    ab = -p.comfort_acc_max * p.comfort_acc_min
    d0 = p.jam_distance + 0.5 * (length_ego + length_front)
    return d0 + speed * p.time_headway + speed * dv / (2.0 * np.sqrt(ab))


def idm_acceleration(
    speed: np.ndarray,
    target_speed: np.ndarray,
    distance: np.ndarray,
    dv: np.ndarray,
    has_front: np.ndarray,
    length_ego: np.ndarray,
    length_front: np.ndarray,
    p: IDMParams,
) -> np.ndarray:
    """IDM acceleration [m/s^2] as highway-env's ``IDMVehicle.acceleration``.

    a = a_max [1 - (max(v,0)/|v0|)^delta] - a_max (d*/d)^2   (the second term only
    where ``has_front``); ``distance`` is between reference points along the lane.
    """
    speed = np.asarray(speed, dtype=float)
    # |not_zero(x)| == max(|x|, eps): the target speed enters as |.| and the distance
    # squared, so the cheaper form gives highway-env's values exactly.
    free = p.comfort_acc_max * (
        1.0 - np.power(np.maximum(speed, 0.0) / np.maximum(np.abs(target_speed), NOT_ZERO_EPS),
                       p.delta)
    )
    d_star = desired_gap(speed, dv, length_ego, length_front, p)
    inter = p.comfort_acc_max * np.square(d_star / np.maximum(np.abs(distance), NOT_ZERO_EPS))
    return free - np.where(has_front, inter, 0.0)
