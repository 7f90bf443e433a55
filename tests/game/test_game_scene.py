"""grdf.game.scene: hand-made scenes lay out as the simulator would, and bad cars are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grdf.errors import ConfigError
from grdf.game.scene import Car, make_scene


def test_a_scene_puts_the_others_first_and_the_platoon_after_them() -> None:
    inp = make_scene([Car(100.0, 1), Car(90.0, 1.5, 24.0, target_lane=2, vy=1.0)],
                     [Car(120.0, 0, 20.0)])
    np.testing.assert_array_equal(inp.platoon, [1, 2])
    np.testing.assert_array_equal(inp.x, [120.0, 100.0, 90.0])
    np.testing.assert_array_equal(inp.y, [0.0, 4.0, 6.0])  # lane x 4 m
    np.testing.assert_array_equal(inp.target_lane, [0, 1, 2])
    assert inp.speed[2] == pytest.approx(math.hypot(24.0, 1.0))
    assert inp.heading[2] == pytest.approx(math.atan2(1.0, 24.0))


@pytest.mark.parametrize("platoon, others, field", [
    ([Car(math.nan, 1)], [], "platoon[0].x"),
    ([Car(100.0, 1), Car(math.inf, 1)], [], "platoon[1].x"),
    ([Car(100.0, 3)], [], "platoon[0].lane"),  # 3 lanes: indices 0-2 (edges at -0.5, 2.5)
    ([Car(100.0, -0.6)], [], "platoon[0].lane"),
    ([Car(100.0, 1, -1.0)], [], "platoon[0].speed"),
    ([Car(100.0, 1)], [Car(50.0, 1, 20.0, vy=math.nan)], "others[0].vy"),
    ([Car(100.0, 1)], [Car(50.0, 1, accel=math.inf)], "others[0].accel"),
    ([Car(100.0, 1, target_lane=1.5)], [], "platoon[0].target_lane"),  # type: ignore[arg-type]
    ([(100.0, 1)], [], "platoon[0]"),
    ([], [], "platoon"),
])
def test_bad_cars_are_refused_naming_the_field(platoon: list, others: list, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        make_scene(platoon, others)
    assert err.value.field == field


def test_cars_on_the_edge_lines_and_off_road_targets_are_allowed() -> None:
    # a car straddling the outer edge line is on the road; a target off it is the lower
    # layer's to refuse (tests/game/test_lower_layer.py)
    inp = make_scene([Car(100.0, 2.5, target_lane=3), Car(90.0, -0.5)])
    np.testing.assert_array_equal(inp.target_lane, [3, 0])
