"""Custom scenes: start an episode from a given set of vehicles.

``Simulator.reset(seed, scene=Scene(...))`` places the scene's HDVs instead of drawing
the initial background traffic (the platoon, the scripted hard brake and the traffic
kept up at the window's edges follow the configuration as usual; give lanes a density
of 0 for a scene that is all there is).  A scene vehicle takes its style's *mean*
parameters (no random spread), so a scene is the same episode whatever the seed until
the seed's own draws (spawns, ramp arrivals) come in.  Scenes load from JSON::

    {"platoon": false,
     "vehicles": [{"x": 120.0, "lane": 1, "speed": 25.0, "style": "normal"},
                  {"x": 80.0, "y": 5.2, "heading": 0.05, "speed": 27.0,
                   "target_speed": 30.0, "delta": 4.2}]}
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from grdf.errors import ConfigError, check_range


@dataclass(frozen=True)
class SceneVehicle:
    """One human-driven vehicle of a scene; (x, y) is the rear axle as everywhere."""

    x: float  # [m]
    speed: float  # [m/s]
    lane: int | None = None  # [-] start lane (its centre line), or give y
    y: float | None = None  # [m] lateral position; default the lane's centre
    heading: float = 0.0  # [rad]
    style: str = "normal"  # name of one of TrafficConfig.styles
    target_speed: float | None = None  # [m/s] desired speed; default its speed
    delta: float | None = None  # [-] IDM exponent; default the style's
    timer: float | None = None  # [s] MOBIL timer; default highway-env's start phase
    length: float = 5.0  # [m]
    width: float = 2.0  # [m]

    def __post_init__(self) -> None:
        for name in ("x", "speed", "heading"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"scene.{name}", getattr(self, name), "a finite number")
        check_range("scene.speed", self.speed, 0.0, 70.0)
        check_range("scene.heading", self.heading, -math.pi / 2, math.pi / 2)
        if self.lane is None and self.y is None:
            raise ConfigError("scene.lane", None, "a lane index or a y position")
        if self.lane is not None and (not isinstance(self.lane, int) or isinstance(self.lane, bool)):
            raise ConfigError("scene.lane", self.lane, "an integer lane index")
        if self.y is not None and not math.isfinite(self.y):
            raise ConfigError("scene.y", self.y, "a finite number")
        if self.target_speed is not None:
            check_range("scene.target_speed", self.target_speed, 0.0, 70.0, low_open=True)
        if self.delta is not None:
            check_range("scene.delta", self.delta, 1.0, 10.0)
        if self.timer is not None:
            check_range("scene.timer", self.timer, 0.0, 100.0)
        check_range("scene.length", self.length, 2.0, 20.0)
        check_range("scene.width", self.width, 1.0, 3.5)


@dataclass(frozen=True)
class Scene:
    """The vehicles an episode starts with."""

    vehicles: tuple[SceneVehicle, ...] = ()
    platoon: bool = True  # False: no CAV on the road (the window stays at platoon.start_x)

    def __post_init__(self) -> None:
        if not all(isinstance(s, SceneVehicle) for s in self.vehicles):
            raise ConfigError("scene.vehicles", type(self.vehicles).__name__,
                              "a tuple of SceneVehicle")


def scene_from_dict(data: Any) -> Scene:
    """A validated :class:`Scene` from plain data (e.g. parsed JSON)."""
    if not isinstance(data, dict) or not isinstance(data.get("vehicles", []), list):
        raise ConfigError("scene", type(data).__name__,
                          'an object {"vehicles": [...], "platoon": true|false}')
    known = {f.name for f in dataclasses.fields(SceneVehicle)}
    vehicles = []
    for k, item in enumerate(data.get("vehicles", [])):
        if not isinstance(item, dict) or not set(item) <= known or not {"x", "speed"} <= set(item):
            raise ConfigError(f"scene.vehicles[{k}]", item,
                              f"an object with x, speed and any of {sorted(known)}")
        try:
            vehicles.append(SceneVehicle(**item))
        except TypeError as exc:  # e.g. a string where a number belongs
            raise ConfigError(f"scene.vehicles[{k}]", item, str(exc)) from None
    extra = set(data) - {"vehicles", "platoon"}
    if extra:
        raise ConfigError(f"scene.{sorted(extra)[0]}", data[sorted(extra)[0]],
                          "only 'vehicles' and 'platoon'")
    platoon = data.get("platoon", True)
    if not isinstance(platoon, bool):
        raise ConfigError("scene.platoon", platoon, "true or false")
    return Scene(tuple(vehicles), platoon)


def load_scene(path: str | Path) -> Scene:
    """Read a scene from a JSON file (module docstring)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError("scene", str(p), f"a readable JSON scene file ({exc})") from None
    return scene_from_dict(data)
