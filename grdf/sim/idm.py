"""Intelligent Driver Model and the ACC model's constant-acceleration heuristic, vectorised.

Gaps are real bumper gaps s between two bodies along the road (centre distance minus
half of each length), so any mix of lengths is right.  highway-env's
``IDMVehicle.acceleration`` measures the distance between body centres of its 5 m cars
and wants ``DISTANCE_WANTED = 5 m + LENGTH`` plus the dynamic part; in bumper gaps that is
IDM with both gap and desired gap shifted by ``gap_offset`` c = 5 m:

    a = a_max [1 - (v/v0)^delta - ((s* + c) / (s + c))^2],
    s* = s0 + v T + v dv / (2 sqrt(a_max b))                      (c > 0, highway-env)
    s* = s0 + max(0, v T + v dv / (2 sqrt(a_max b)))              (c = 0)

c = 0 is Treiber & Kesting's IDM (*Traffic Flow Dynamics*, Eq. 11.3; SUMO's
``MSCFModel_IDM``): its dynamic part never goes below 0, so a driver does not brake
because the car ahead pulls away faster than v T / (v / (2 sqrt(a b))).  highway-env has
no such floor, and c > 0 keeps highway-env's form exactly.  The equilibrium gap at speed v
is s_e = (s0 + c + v T) / sqrt(1 - (v/v0)^delta) - c.

The ACC model (Kesting, Treiber & Helbing 2010, Phil. Trans. R. Soc. A 368) blends IDM
with the constant-acceleration heuristic (CAH) so that a driver does not brake far
harder than needed when a car cuts in at a short gap but no closing speed:

    a_ACC = a_IDM                                                if a_IDM >= a_CAH
          = (1 - c_cool) a_IDM + c_cool [a_CAH + b tanh((a_IDM - a_CAH) / b)]  otherwise.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grdf import libm

NOT_ZERO_EPS = 1e-2  # highway-env utils.not_zero
HIGHWAY_ENV_GAP_OFFSET = 5.0  # [m] highway-env's IDM distances are centre to centre of 5 m cars
CAH_MIN_GAP = 0.1  # [m] below this bumper gap the CAH is undefined: IDM alone decides


class IDMParams(NamedTuple):
    """Per-vehicle IDM parameters (arrays of one shape, or scalars)."""

    comfort_acc_max: np.ndarray | float  # [m/s^2] a
    comfort_acc_min: np.ndarray | float  # [m/s^2] -b (negative)
    jam_distance: np.ndarray | float  # [m] s0, bumper to bumper
    time_headway: np.ndarray | float  # [s] T
    delta: np.ndarray | float  # [-]
    gap_offset: np.ndarray | float = HIGHWAY_ENV_GAP_OFFSET  # [m] c (module docstring)


def clamp(x: np.ndarray, lo: float | np.ndarray, hi: float | np.ndarray) -> np.ndarray:
    """min(max(x, lo), hi): ``np.clip`` without its dispatch overhead on small arrays."""
    return np.minimum(np.maximum(x, lo), hi)


def desired_gap(speed: np.ndarray, dv: np.ndarray, p: IDMParams) -> np.ndarray:
    """IDM desired bumper gap s* = s0 + v T + v dv / (2 sqrt(a b)) [m], with dv the
    closing speed (ego minus front, projected on the ego's direction); where
    ``gap_offset`` is 0, Treiber's s0 + max(0, v T + v dv / (2 sqrt(a b))) (module
    docstring)."""
    ab = -p.comfort_acc_max * p.comfort_acc_min
    headway = speed * p.time_headway
    closing = speed * dv / (2.0 * np.sqrt(ab))
    s_star = p.jam_distance + headway + closing
    treiber = np.asarray(p.gap_offset) == 0.0
    if not np.any(treiber):
        return s_star
    floored = p.jam_distance + np.maximum(headway + closing, 0.0)
    return np.where(treiber, floored, s_star)


def idm_acceleration(
    speed: np.ndarray,
    target_speed: np.ndarray,
    gap: np.ndarray,
    dv: np.ndarray,
    has_front: np.ndarray,
    p: IDMParams,
) -> np.ndarray:
    """IDM acceleration [m/s^2] on bumper ``gap`` (module docstring); the interaction term
    only where ``has_front``.  With ``gap_offset`` = 5 m this is highway-env's
    ``IDMVehicle.acceleration`` for its 5 m cars."""
    speed = np.asarray(speed, dtype=float)
    # |not_zero(x)| == max(|x|, eps): the target speed enters as |.| and the distance
    # squared, so the cheaper form gives highway-env's values exactly.
    free = p.comfort_acc_max * (
        1.0 - libm.power(np.maximum(speed, 0.0) / np.maximum(np.abs(target_speed), NOT_ZERO_EPS),
                       p.delta)
    )
    ratio = (desired_gap(speed, dv, p) + p.gap_offset) / np.maximum(
        np.abs(gap + p.gap_offset), NOT_ZERO_EPS)
    return free - np.where(has_front, p.comfort_acc_max * np.square(ratio), 0.0)


def equilibrium_gap(speed: float, target_speed: float, p: IDMParams) -> float:
    """Bumper gap [m] at which IDM holds ``speed`` behind a leader of the same speed."""
    root = np.sqrt(1.0 - (speed / target_speed) ** p.delta)
    return float((p.jam_distance + p.gap_offset + speed * p.time_headway) / root - p.gap_offset)


def cah_acceleration(
    speed: np.ndarray, lead_speed: np.ndarray, lead_accel: np.ndarray, gap: np.ndarray,
    acc_max: np.ndarray,
) -> np.ndarray:
    """Constant-acceleration heuristic [m/s^2]: the acceleration that just avoids a crash
    if the leader keeps its (bounded) acceleration, Kesting et al. 2010, Eq. 2.4."""
    a_l = np.minimum(lead_accel, acc_max)
    two_s = 2.0 * np.maximum(gap, CAH_MIN_GAP)
    dv = speed - lead_speed
    two_s_a = two_s * a_l
    denom = lead_speed * lead_speed - two_s_a  # >= 0 whenever the first case applies
    # (a leader standing still with a_l = 0 is 0/0 in the first case; its limit is the
    # second case, -v^2 / (2 s))
    stops = (lead_speed * dv <= -two_s_a) & (denom > 1e-9)
    closing = np.maximum(dv, 0.0)
    a_stop = speed * speed * a_l / np.where(stops, denom, 1.0)
    return np.where(stops, a_stop, a_l - closing * closing / two_s)


def acc_blend(a_idm: np.ndarray, a_cah: np.ndarray, comfort_decel: np.ndarray,
              coolness: float) -> np.ndarray:
    """ACC model acceleration from its IDM and CAH parts (module docstring, Eq. 2.5);
    ``comfort_decel`` is b > 0, ``coolness`` c in [0, 1] (0: IDM alone)."""
    if coolness == 0.0:
        return a_idm
    blend = (1.0 - coolness) * a_idm + coolness * (
        a_cah + comfort_decel * libm.tanh((a_idm - a_cah) / comfort_decel))
    return np.where(a_idm >= a_cah, a_idm, blend)
