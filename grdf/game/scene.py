"""Hand-made road snapshots (:class:`~grdf.sim.interface.ControlInput`) for tests, examples, benches.

A scene is a platoon (leader first) and other vehicles, each a :class:`Car` given by its
rear-axle x, its lane (fractional lanes put a car between two lane centres, e.g. mid lane
change), its longitudinal and lateral speeds and its acceleration.  :func:`make_scene` lays
them out as the simulator would hand them to a controller: the others occupy the first
slots and the platoon the slots after them (so slot numbers and platoon indices differ, as
they do in the simulator).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from grdf.errors import ConfigError, check_range
from grdf.sim.interface import ControlInput

__all__ = ["Car", "make_scene"]


class Car(NamedTuple):
    """One vehicle of a hand-made scene."""

    x: float  # [m] rear axle
    lane: float  # [-] lane index; y = lane * lane_width (fractional: between two lanes)
    speed: float = 25.0  # [m/s] along the road
    target_lane: int | None = None  # [-] lane it steers to (default: the nearest lane)
    vy: float = 0.0  # [m/s] lateral speed (+ = towards higher lane indices, i.e. right)
    accel: float = 0.0  # [m/s^2] along the heading
    crashed: bool = False


def make_scene(
    platoon: Sequence[Car],
    others: Sequence[Car] = (),
    *,
    lanes_count: int = 3,
    lane_width: float = 4.0,
    time: float = 0.0,
    step: int = 0,
    dt: float = 1.0 / 15.0,
    length: float = 5.0,
    width: float = 2.0,
    rear_overhang: float = 1.0,
    wheelbase: float = 3.0,
) -> ControlInput:
    """The :class:`ControlInput` of a scene (all slots active, every car ``length`` x ``width``)."""
    if not platoon:
        raise ConfigError("platoon", len(platoon), "at least one car")
    check_range("lanes_count", lanes_count, 1, 8)
    check_range("lane_width", lane_width, 0.0, None, low_open=True)
    cars = list(others) + list(platoon)
    n_all = len(cars)
    x = np.array([c.x for c in cars], dtype=float)
    y = np.array([c.lane for c in cars], dtype=float) * lane_width
    vx = np.array([c.speed for c in cars], dtype=float)
    vy = np.array([c.vy for c in cars], dtype=float)
    lane = np.clip(np.floor(y / lane_width + 0.5), 0, lanes_count - 1).astype(np.int64)
    target = np.array([lane[k] if c.target_lane is None else c.target_lane
                       for k, c in enumerate(cars)], dtype=np.int64)  # fmt: skip
    return ControlInput(
        time=float(time), step=int(step), dt=float(dt), x=x, y=y,
        heading=np.arctan2(vy, vx), speed=np.hypot(vx, vy),
        accel=np.array([c.accel for c in cars], dtype=float), steering=np.zeros(n_all),
        length=np.full(n_all, float(length)), width=np.full(n_all, float(width)),
        lane=lane, target_lane=target, active=np.ones(n_all, dtype=bool),
        crashed=np.array([c.crashed for c in cars], dtype=bool),
        platoon=np.arange(len(others), n_all, dtype=np.int64),
        lanes_count=int(lanes_count), lane_width=float(lane_width),
        rear_overhang=float(rear_overhang), wheelbase=float(wheelbase),
        vid=np.arange(n_all, dtype=np.int64),
    )  # fmt: skip
