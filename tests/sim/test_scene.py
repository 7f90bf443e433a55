"""Custom scenes: Simulator.reset(seed, scene=...) and JSON scene files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from grdf.errors import ConfigError
from grdf.sim.config import NORMAL, LaneTraffic, SimConfig, TrafficConfig
from grdf.sim.scene import Scene, SceneVehicle, load_scene, scene_from_dict
from grdf.sim.simulator import Simulator
from grdf.sim.state import CAV, HDV

QUIET = SimConfig(traffic=TrafficConfig(lanes=(LaneTraffic(density=0.0),) * 3))

SCENE_JSON = {
    "platoon": True,
    "vehicles": [
        {"x": 160.0, "lane": 1, "speed": 22.0, "style": "aggressive"},
        {"x": 60.0, "y": 5.0, "heading": 0.05, "speed": 27.0, "target_speed": 30.0,
         "delta": 4.2, "timer": 0.3},
    ],
}


def test_scene_places_exactly_its_vehicles(tmp_path: Path) -> None:
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(SCENE_JSON))
    scene = load_scene(path)
    sim = Simulator(QUIET)
    sim.reset(3, scene=scene)
    v = sim.v
    hdv = np.flatnonzero(v.active & (v.kind == HDV))
    cav = np.flatnonzero(v.active & (v.kind == CAV))
    assert cav.size == QUIET.platoon.size and hdv.size == 2
    a, b = hdv
    assert (v.x[a], v.y[a], v.speed[a], v.target_speed[a]) == (160.0, 4.0, 22.0, 22.0)
    assert v.style[a] == 2 and v.time_headway[a] == QUIET.traffic.styles[2].time_headway
    assert (v.x[b], v.y[b], v.heading[b], v.delta[b], v.timer[b]) == (60.0, 5.0, 0.05, 4.2, 0.3)
    assert v.target_speed[b] == 30.0 and v.jam_distance[b] == NORMAL.jam_distance
    assert v.lane[b] == 1 and v.target_lane[b] == 1  # judged at its body centre


def test_a_scene_does_not_depend_on_the_seed_until_the_seed_draws() -> None:
    scene = scene_from_dict(SCENE_JSON)
    runs = []
    for seed in (1, 2):
        sim = Simulator(QUIET)
        sim.reset(seed, scene=scene)
        for _ in range(30):  # density 0: nothing is ever drawn
            sim.step(np.zeros(3), np.zeros(3))
        runs.append(sim.v.x.copy())
    np.testing.assert_array_equal(runs[0], runs[1])


def test_no_platoon_on_the_road() -> None:
    sim = Simulator(QUIET)
    sim.reset(0, scene=Scene((SceneVehicle(x=50.0, lane=0, speed=10.0),), platoon=False))
    assert not sim.v.active[sim.platoon].any() and sim.v.active.sum() == 1


@pytest.mark.parametrize("data, field", [
    ({"vehicles": [{"x": 1.0, "speed": 2.0}]}, "scene.lane"),
    ({"vehicles": [{"x": 1.0, "speed": -2.0, "lane": 0}]}, "scene.speed"),
    ({"vehicles": [{"x": "far", "speed": 2.0, "lane": 0}]}, "scene.vehicles[0]"),
    ({"vehicles": [{"x": 1.0, "speed": 2.0, "lane": 0, "colour": "red"}]}, "scene.vehicles[0]"),
    ({"vehicles": [], "weather": "rain"}, "scene.weather"),
    ({"vehicles": [], "platoon": "yes"}, "scene.platoon"),
    ([1, 2], "scene"),
])
def test_bad_scene_data_names_the_field(data: object, field: str) -> None:
    with pytest.raises(ConfigError) as exc:
        scene_from_dict(data)
    assert exc.value.field == field


def test_scene_checked_against_the_road(tmp_path: Path) -> None:
    sim = Simulator(QUIET)
    with pytest.raises(ConfigError, match="lane"):
        sim.reset(0, scene=Scene((SceneVehicle(x=1.0, lane=3, speed=1.0),)))
    with pytest.raises(ConfigError, match="style"):
        sim.reset(0, scene=Scene((SceneVehicle(x=1.0, lane=0, speed=1.0, style="sleepy"),)))
    many = tuple(SceneVehicle(x=10.0 * i, lane=0, speed=1.0) for i in range(200))
    with pytest.raises(ConfigError, match="capacity"):
        sim.reset(0, scene=Scene(many))
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ConfigError, match="scene"):
        load_scene(tmp_path / "bad.json")
