"""Driving risk field (kinetic field of the driving-safety-field family, Eq. 12).

The paper's Eq. 12 is garbled; following SPEC "Driving risk field" it is read as

    E_i(p) = GRM / max(d_i, d_min)^k1 * exp(k2 * v_rel,i * cos(theta_i))

where ``d_i`` is the distance from the body centre of object ``i`` to the query point ``p``,
``v_rel,i`` the velocity of ``i`` relative to the ego (the observer at ``p``) and ``theta_i``
the angle between that relative velocity and the vector from ``i`` to ``p``.  The product
``|v_rel,i| cos(theta_i)`` is the closing speed of ``i`` towards ``p``: positive when ``i``
approaches the point, so the field is larger ahead of a moving object than behind it.

``r_ris`` (the upper layer's risk penalty, and ``P_ris`` of the lower layer per vehicle) is the
largest ``E_i`` over objects (and platoon vehicles), divided by the same expression at
``d = d_min`` and the largest closing speed ``v_max``, clipped to [0, 1].

All inputs are plain NumPy arrays; positions are vehicle reference points (rear-axle centres)
in the road frame and are shifted along x to the body centre (``centre_offset``) before use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grdf import libm
from grdf.errors import ConfigError, check_finite, check_range, number_array, params_or_default

__all__ = [
    "RiskFieldParams",
    "closing_speed",
    "field_at",
    "field_normaliser",
    "kinetic_field",
    "max_risk_per_vehicle",
    "platoon_risk",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RiskFieldParams:
    """Parameters of the kinetic risk field (Eq. 12 as read by SPEC)."""

    k1: float = 2.0  # [-] distance exponent (inverse-square law, Wang et al. 2016)
    k2: float = 0.05  # [s/m] velocity gain: exp(0.05 * 40) ~ 7.4x at the speed cap
    d_min: float = 5.0  # [m] distances below this are clipped (one vehicle length)
    grm: float = 1.0  # [-] G * R_i * M_i; identical for all objects, cancels in r_ris
    v_max: float = 40.0  # [m/s] largest closing speed, used in the normaliser of r_ris
    v_cap: float = 40.0  # [m/s] projected closing speeds are clipped to [-v_cap, v_cap]
    vehicle_length: float = 5.0  # [m] body length; body centre = x + length/2 - rear_overhang
    rear_overhang: float = 1.0  # [m] rear bumper to rear axle (reference point)

    def __post_init__(self) -> None:
        check_range("k1", self.k1, 0.0, 10.0)
        check_range("k2", self.k2, 0.0, 1.0)
        check_range("d_min", self.d_min, 0.0, None, low_open=True)
        check_range("grm", self.grm, 0.0, None, low_open=True)
        check_range("v_max", self.v_max, 0.0, None, low_open=True)
        check_range("v_cap", self.v_cap, 0.0, None, low_open=True)
        check_range("vehicle_length", self.vehicle_length, 0.0, None, low_open=True)
        check_range("rear_overhang", self.rear_overhang, 0.0, self.vehicle_length)

    @property
    def centre_offset(self) -> float:
        """Longitudinal offset [m] from the reference point (rear axle) to the body centre."""
        return 0.5 * self.vehicle_length - self.rear_overhang


def _as_points(name: str, value: ArrayLike) -> FloatArray:
    """Return ``value`` as a float (K, 2) array or raise ConfigError."""
    arr = number_array(name, value, "an array of numbers of shape (K, 2)")
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ConfigError(name, arr.shape, "an array of shape (K, 2)")
    return arr


def _shifted(pos: FloatArray, offset: float | FloatArray) -> FloatArray:
    """Shift reference points along x by ``offset`` (scalar or per row)."""
    out = pos.copy()
    out[:, 0] += offset
    return out


def _velocities(name: str, value: ArrayLike, count: int) -> FloatArray:
    """Velocities of ``count`` observers: (2,) for all of them or (count, 2), as (count, 2)."""
    ev = number_array(name, value, f"an array of numbers of shape (2,) or ({count}, 2)")
    if ev.ndim == 1 and ev.shape == (2,):
        ev = np.broadcast_to(ev, (count, 2))
    if ev.shape != (count, 2):
        raise ConfigError(name, ev.shape, f"shape (2,) or ({count}, 2)")
    return ev


def _geometry(
    p: FloatArray, o: FloatArray, ov: FloatArray, ego_vel: ArrayLike,
    names: tuple[str, str, str, str] = ("points", "obj_pos", "obj_vel", "ego_vel"),
) -> tuple[FloatArray, FloatArray]:
    """Distances (P, N) from every object to every point and closing speeds (P, N).

    ConfigError for a NaN or an infinity in an input (``names``: the callers' names of p, o,
    ov, ego_vel): every input element enters some v_rel . r, so their sum of squares is
    finite iff all inputs are (an overflow falls back to the exact test) - one reduction."""
    ev = _velocities(names[3], ego_vel, p.shape[0])
    if ov.shape != o.shape:
        raise ConfigError(names[2], ov.shape, f"same shape as {names[1]} {o.shape}")
    r = p[:, None, :] - o[None, :, :]  # (P, N, 2): from object i to point p
    v_rel = ov[None, :, :] - ev[:, None, :]  # (P, N, 2): object velocity relative to ego
    dist = np.hypot(r[..., 0], r[..., 1])
    dot = np.einsum("pnk,pnk->pn", v_rel, r)
    if not math.isfinite(np.vdot(dot, dot)):  # (vdot: the cheapest reduction here)
        check_finite(*zip(names, (p, o, ov, ev), strict=True))
    # |v_rel| cos(theta) = v_rel . r / |r|; 0 where the point sits on the object
    v_close = np.divide(dot, dist, out=np.zeros_like(dot), where=dist > 0.0)
    return dist, v_close


def closing_speed(
    points: ArrayLike,
    obj_pos: ArrayLike,
    obj_vel: ArrayLike,
    ego_vel: ArrayLike,
) -> FloatArray:
    """Closing speed |v_rel| cos(theta) [m/s] of every object towards every point, shape (P, N).

    ``points`` and ``obj_pos`` are taken as given (no centre shift).  A point that coincides
    with an object gets closing speed 0 (the direction is undefined).
    """
    p = _as_points("points", points)
    o = _as_points("obj_pos", obj_pos)
    ov = _as_points("obj_vel", obj_vel)
    return _geometry(p, o, ov, ego_vel)[1]


def kinetic_field(dist: FloatArray, v_close: FloatArray, params: RiskFieldParams) -> FloatArray:
    """Eq. 12 kernel on arrays of any shape: grm / max(d, d_min)^k1 * exp(k2 * clip(v_close)).

    ``dist`` [m] object-to-point distances, ``v_close`` [m/s] closing speeds of the objects
    towards the points (see :func:`closing_speed`); divide by :func:`field_normaliser` for r_ris.
    """
    d = np.maximum(dist, params.d_min)
    v = np.minimum(np.maximum(v_close, -params.v_cap), params.v_cap)  # (np.clip is slower)
    return params.grm / libm.array_power(d, params.k1) * libm.exp(params.k2 * v)


def field_normaliser(params: RiskFieldParams) -> float:
    """Eq. 12 denominator: the field at d = d_min and closing speed v_max."""
    return float(params.grm / params.d_min**params.k1 * libm.exp(params.k2 * params.v_max))


def _field_matrix(
    points: FloatArray,
    obj_pos: FloatArray,
    obj_vel: FloatArray,
    ego_vel: ArrayLike,
    params: RiskFieldParams,
    obj_centre_offset: float | ArrayLike | None,
    names: tuple[str, str, str, str],
) -> FloatArray:
    """Per-point, per-object field E_i(p), shape (P, N) (``names``: see _geometry)."""
    off: float | FloatArray
    if obj_centre_offset is None:
        off = params.centre_offset
    else:
        off = _offsets(obj_centre_offset, obj_pos.shape[0])
    dist, v_close = _geometry(points, _shifted(obj_pos, off), obj_vel, ego_vel, names)
    return kinetic_field(dist, v_close, params)


def _offsets(value: float | ArrayLike, count: int) -> FloatArray:
    """``obj_centre_offset`` as (count,) finite floats (a scalar is repeated), or ConfigError."""
    allowed = f"finite numbers, a scalar or shape ({count},)"
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError("obj_centre_offset", value, allowed) from None
    if arr.shape not in ((), (count,)) or not np.isfinite(arr).all():
        raise ConfigError("obj_centre_offset", value, allowed)
    return np.broadcast_to(arr, (count,))


def field_at(
    points: ArrayLike,
    obj_pos: ArrayLike,
    obj_vel: ArrayLike,
    ego_vel: ArrayLike,
    params: RiskFieldParams | None = None,
    reduce: Literal["sum", "max"] = "sum",
    obj_centre_offset: float | ArrayLike | None = None,
) -> FloatArray:
    """Raw risk field at query points, shape (P,), reduced over objects by ``reduce``.

    ``points`` (P, 2) are query points used as given; ``obj_pos`` (N, 2) are object reference
    points (rear axles), shifted by ``obj_centre_offset`` (default ``params.centre_offset``,
    scalar or (N,)) to the body centre; ``obj_vel`` (N, 2); ``ego_vel`` (2,) or (P, 2) is the
    velocity of the observer at each point.  ``reduce='sum'`` superposes the objects' fields
    (the usual heat map); ``reduce='max'`` keeps the strongest one (what r_ris uses).  With no
    objects the field is 0 everywhere.
    """
    prm = params_or_default(params, RiskFieldParams)
    if reduce not in ("sum", "max"):
        raise ConfigError("reduce", reduce, "one of 'sum', 'max'")
    p = _as_points("points", points)
    o = _as_points("obj_pos", obj_pos)
    ov = _as_points("obj_vel", obj_vel)
    if o.shape[0] == 0 or p.shape[0] == 0:
        check_finite(("points", p), ("obj_pos", o), ("obj_vel", ov))
        return np.zeros(p.shape[0])
    e = _field_matrix(p, o, ov, ego_vel, prm, obj_centre_offset,
                      ("points", "obj_pos", "obj_vel", "ego_vel"))  # fmt: skip
    return e.sum(axis=1) if reduce == "sum" else e.max(axis=1)


def max_risk_per_vehicle(
    ego_pos: ArrayLike,
    ego_vel: ArrayLike,
    obj_pos: ArrayLike,
    obj_vel: ArrayLike,
    params: RiskFieldParams | None = None,
) -> FloatArray:
    """Normalised risk per ego vehicle (P_ris), shape (n,), each in [0, 1].

    Eq. 12: max over objects of E_i at the ego's body centre, divided by the field at d_min and
    closing speed v_max, clipped to [0, 1].  ``ego_pos``/``obj_pos`` are reference points (rear
    axles) and are both shifted to the body centre.  Objects must not include the ego itself
    (pass the other vehicles only).  No objects -> zeros.
    """
    prm = params_or_default(params, RiskFieldParams)
    ep = _as_points("ego_pos", ego_pos)
    ev = _as_points("ego_vel", ego_vel)
    if ev.shape != ep.shape:
        raise ConfigError("ego_vel", ev.shape, f"same shape as ego_pos {ep.shape}")
    o = _as_points("obj_pos", obj_pos)
    ov = _as_points("obj_vel", obj_vel)
    if o.shape[0] == 0 or ep.shape[0] == 0:
        check_finite(("ego_pos", ep), ("ego_vel", ev), ("obj_pos", o), ("obj_vel", ov))
        return np.zeros(ep.shape[0])
    q = _shifted(ep, prm.centre_offset)
    e = _field_matrix(q, o, ov, ev, prm, None, ("ego_pos", "obj_pos", "obj_vel", "ego_vel"))
    e = e.max(axis=1)
    # Eq. 12: r_ris = max_i E_i / E(d_min, v_max)
    return np.minimum(np.maximum(e / field_normaliser(prm), 0.0), 1.0)  # (np.clip is slower)


def platoon_risk(
    ego_pos: ArrayLike,
    ego_vel: ArrayLike,
    obj_pos: ArrayLike,
    obj_vel: ArrayLike,
    params: RiskFieldParams | None = None,
) -> float:
    """r_ris (Eq. 12): the largest normalised field over objects and platoon vehicles, in [0, 1]."""
    per = max_risk_per_vehicle(ego_pos, ego_vel, obj_pos, obj_vel, params)
    return float(per.max()) if per.size else 0.0
