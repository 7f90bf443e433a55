"""The interface between the simulator and whatever drives the platoon's CAVs.

Each simulation step the simulator builds a :class:`ControlInput` (a read-only
snapshot of the road) and asks the platoon's controller for one acceleration and
one steering angle per CAV.  Anything with an ``act`` method of that signature is a
controller: the built-in reference controller (:mod:`grdf.sim.reference`), the
execution layer (:mod:`grdf.control.platoon`) and the baselines.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from grdf.errors import ConfigError


@dataclass(frozen=True, kw_only=True, slots=True)
class ControlInput:
    """Snapshot of the road handed to a platoon controller each step.

    Built with keyword arguments only, so that a new field cannot silently shift the others;
    a modified copy is ``dataclasses.replace(inp, field=value)``.

    Arrays are indexed by vehicle (all vehicles on the road, HDVs and CAVs);
    ``platoon`` lists the indices of the platoon's CAVs, front (leader) first.
    Road frame: x along the road [m], y across it [m], lane k has its centre at
    y = k * lane_width (lane 0 is the leftmost; a left change decreases y).
    (x, y) is the rear-axle centre; the body spans [x - rear_overhang,
    x - rear_overhang + length] along the heading.
    """

    time: float  # [s] simulated time
    step: int  # [-] step counter
    dt: float  # [s] simulation step
    x: np.ndarray  # [m]
    y: np.ndarray  # [m]
    heading: np.ndarray  # [rad], 0 = along the road, positive towards +y (right)
    speed: np.ndarray  # [m/s]
    accel: np.ndarray  # [m/s^2] last applied longitudinal acceleration
    steering: np.ndarray  # [rad] last applied front-wheel angle
    length: np.ndarray  # [m]
    width: np.ndarray  # [m]
    lane: np.ndarray  # [-] int, current (closest) lane, ramp lane = lanes_count
    target_lane: np.ndarray  # [-] int, lane the vehicle is steering to
    active: np.ndarray  # bool, vehicle slot in use
    crashed: np.ndarray  # bool
    platoon: np.ndarray  # int indices of the CAVs, leader first
    lanes_count: int  # [-] main-road lanes
    lane_width: float  # [m]
    rear_overhang: float  # [m] rear bumper to rear axle
    wheelbase: float  # [m] CAV wheelbase of the kinematic bicycle
    vid: np.ndarray | None = None  # int id of the vehicle in each slot (a slot is reused)


_STATE_FIELDS = ("x", "y", "heading", "speed", "accel")  # what check_control_input checks


def non_members(inp: ControlInput) -> np.ndarray:
    """The active vehicles that are not platoon CAVs, ascending (what
    ``np.flatnonzero(active)[~np.isin(..., platoon)]`` gives, by a mask)."""
    pl = np.asarray(inp.platoon)
    if pl.dtype.kind not in "iu":  # (isin's comparison by value)
        others = np.flatnonzero(inp.active)
        return others[~np.isin(others, pl)]
    keep = np.array(inp.active, dtype=bool)
    keep[pl[(pl >= 0) & (pl < keep.size)]] = False
    return np.flatnonzero(keep)


def check_control_input(inp: ControlInput) -> None:
    """:class:`~grdf.errors.ConfigError` naming ``inp.<field>`` unless the active vehicles'
    states are finite and ``platoon`` lists active slots (for a ControlInput built outside
    the simulator, e.g. from another one, before a controller or lower layer uses it)."""
    active = np.asarray(inp.active, dtype=bool)
    n = active.size
    states = [np.asarray(getattr(inp, name), dtype=float) for name in _STATE_FIELDS]
    for name, values in zip(_STATE_FIELDS, states):
        if values.shape != (n,):
            raise ConfigError(f"inp.{name}", values.shape, f"one value per slot ({n})")
    # one isfinite over all five (it runs at every decision); on a failure, find the field
    finite = np.isfinite(np.stack(states))
    if not finite.all():
        for name, ok in zip(_STATE_FIELDS, finite):
            if not ok[active].all():
                raise ConfigError(f"inp.{name}", "non-finite",
                                  "finite values for the active vehicles")
    platoon = np.asarray(inp.platoon)
    slots = platoon.tolist() if platoon.dtype.kind in "iu" and platoon.ndim == 1 else None
    if not slots or not all(0 <= k < n and active[k] for k in slots):
        raise ConfigError("inp.platoon", platoon.tolist(), f"slots of active vehicles in [0, {n})")


class PlatoonController(Protocol):
    """Gives every platoon CAV its acceleration [m/s^2] and steering angle [rad]."""

    name: str

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """Start a new episode."""

    def act(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """Return (acceleration, steering), each of shape (len(inp.platoon),)."""
