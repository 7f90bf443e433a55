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

from grdf import libm
from grdf.errors import ConfigError, check_int, check_range
from grdf.sim.interface import ControlInput

__all__ = ["Car", "make_scene", "random_scene"]


class Car(NamedTuple):
    """One vehicle of a hand-made scene."""

    x: float  # [m] rear axle
    lane: float  # [-] lane index; y = lane * lane_width (fractional: between two lanes)
    speed: float = 25.0  # [m/s] along the road
    target_lane: int | None = None  # [-] lane it steers to (default: the nearest lane)
    vy: float = 0.0  # [m/s] lateral speed (+ = towards higher lane indices, i.e. right)
    accel: float = 0.0  # [m/s^2] along the heading
    crashed: bool = False


def _check_car(name: str, car: Car, lanes_count: int) -> None:
    """ConfigError naming ``name.field`` unless ``car`` has finite numbers and sits on the
    carriageway (its lane within the outer lanes' edges); a target lane is any integer (one
    off the road is what a lower layer must refuse to steer to)."""
    if not isinstance(car, Car):
        raise ConfigError(name, car, "a Car")
    check_range(f"{name}.x", car.x)
    check_range(f"{name}.lane", car.lane, -0.5, lanes_count - 0.5)
    check_range(f"{name}.speed", car.speed, 0.0, None)
    check_range(f"{name}.vy", car.vy)
    check_range(f"{name}.accel", car.accel)
    if car.target_lane is not None:
        check_int(f"{name}.target_lane", car.target_lane)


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
    for group, given in (("platoon", platoon), ("others", others)):
        for k, car in enumerate(given):
            _check_car(f"{group}[{k}]", car, lanes_count)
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
        heading=libm.arctan2(vy, vx), speed=np.hypot(vx, vy),
        accel=np.array([c.accel for c in cars], dtype=float), steering=np.zeros(n_all),
        length=np.full(n_all, float(length)), width=np.full(n_all, float(width)),
        lane=lane, target_lane=target, active=np.ones(n_all, dtype=bool),
        crashed=np.array([c.crashed for c in cars], dtype=bool),
        platoon=np.arange(len(others), n_all, dtype=np.int64),
        lanes_count=int(lanes_count), lane_width=float(lane_width),
        rear_overhang=float(rear_overhang), wheelbase=float(wheelbase),
        vid=np.arange(n_all, dtype=np.int64),
    )  # fmt: skip


def random_scene(
    rng: np.random.Generator,
    n: int,
    n_others: int = 20,
    *,
    lanes_count: int = 3,
    spread: float = 0.3,
    min_gap: float = 12.0,
) -> ControlInput:
    """A random road: an n-CAV platoon around the middle lane, ``n_others`` HDVs around it.

    Members sit about 10 m apart; each is moved to a random lane with probability ``spread``
    (a split platoon) and may be in mid lane change.  HDVs are spread over 100 m behind to
    200 m ahead of the platoon at 18-30 m/s, some braking or changing lanes; no two cars of a
    lane are closer than ``min_gap`` (rear axle to rear axle).
    """
    check_range("n", n, 1, 8)
    mid = lanes_count // 2
    px = 300.0 - np.concatenate([[0.0], np.cumsum(rng.uniform(9.0, 16.0, n - 1))])
    plane = np.where(rng.random(n) < spread, rng.integers(0, lanes_count, n), mid).astype(float)
    changing = rng.random(n) < 0.15
    shift = np.where(changing, rng.choice([-0.5, 0.5], n), 0.0)
    plane = np.clip(plane + shift, 0.0, lanes_count - 1.0)
    top = lanes_count - 1
    platoon = [Car(float(x), float(ln), float(rng.uniform(22.0, 27.0)),
                   target_lane=int(min(max(np.floor(ln + 0.5 + 0.5 * np.sign(s)), 0), top))
                   if s else None)
               for x, ln, s in zip(px, plane, shift)]  # fmt: skip
    taken = [(float(x), int(round(ln))) for x, ln in zip(px, plane)]
    others: list[Car] = []
    for _ in range(50 * n_others):
        if len(others) == n_others:
            break
        x = float(rng.uniform(px[-1] - 100.0, px[0] + 200.0))
        lane = int(rng.integers(0, lanes_count))
        if any(ln == lane and abs(x - x0) < min_gap for x0, ln in taken):
            continue
        taken.append((x, lane))
        target, vy = lane, 0.0
        if rng.random() < 0.1:  # an HDV changing lanes
            target = int(np.clip(lane + rng.choice([-1, 1]), 0, lanes_count - 1))
            vy = float(np.sign(target - lane)) * rng.uniform(0.5, 1.5)
        accel = float(rng.uniform(-6.0, -2.0)) if rng.random() < 0.1 else 0.0
        others.append(Car(x, float(lane), float(rng.uniform(18.0, 30.0)), target, vy, accel))
    return make_scene(platoon, others, lanes_count=lanes_count)
