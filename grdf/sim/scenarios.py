"""The paper's scenarios as typed default configurations.

- ``cut-in`` (Case 1, lateral risk): a three-lane highway with an on-ramp whose steady
  flow congests the rightmost lane next to the platoon (middle lane); the right lane is
  dense and 60 % of its drivers are aggressive, so they cut into the middle lane ahead of
  and into the platoon.
- ``hard-brake`` (Case 2, longitudinal risk): the vehicle directly ahead of the leader
  brakes hard at a random time, to a low speed.
- ``free``: ordinary traffic, no forced emergency.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from grdf.errors import ConfigError
from grdf.sim.config import (
    SCENARIOS,
    HardBrakeConfig,
    LaneTraffic,
    RoadConfig,
    SimConfig,
    TrafficConfig,
)


def _cut_in() -> SimConfig:
    road = RoadConfig(lanes_count=3, ramp=True, ramp_start=0.0, merge_start=200.0,
                      merge_length=400.0)
    traffic = TrafficConfig(
        lanes=(
            LaneTraffic(density=8.0, speed_mean=27.0, speed_std=2.0),
            # The platoon's lane: light and fast outside disturbances.
            LaneTraffic(density=6.0, speed_mean=27.0, speed_std=2.0),
            # Dense lane next to the ramp, 55 % aggressive drivers (they want ~29 m/s):
            # held up by the merging ramp queue, they cut into the middle lane.
            LaneTraffic(density=50.0, speed_mean=25.0, speed_std=2.0,
                        style_weights=(0.1, 0.35, 0.55)),
        ),
        # A ramp full of slow cars (the queue seen from the window holds about
        # ramp_flow / ramp_speed vehicles per metre, as many as fit): they congest the
        # rightmost lane inside the merge zone.
        ramp_flow=1.5,
        ramp_speed=7.0,
        ramp_aggressive_share=0.3,
    )
    return SimConfig(scenario="cut-in", road=road, traffic=traffic)


def _hard_brake() -> SimConfig:
    traffic = TrafficConfig(
        lanes=(
            LaneTraffic(density=10.0, speed_mean=27.0, speed_std=2.0),
            LaneTraffic(density=8.0, speed_mean=25.0, speed_std=2.0),
            LaneTraffic(density=12.0, speed_mean=23.0, speed_std=2.0),
        ),
    )
    return SimConfig(scenario="hard-brake", traffic=traffic,
                     hard_brake=HardBrakeConfig(enabled=True))


def _free() -> SimConfig:
    # Light, fluent traffic (10 veh/km/lane): at 20 veh/km/lane IDM's own equilibrium
    # speed for a 25 m/s desired speed is 19.6 m/s (T = 1.5 s, s0 = 5 m), not free flow.
    traffic = TrafficConfig(
        lanes=(
            LaneTraffic(density=10.0, speed_mean=27.0, speed_std=2.0),
            LaneTraffic(density=10.0, speed_mean=25.0, speed_std=2.0),
            LaneTraffic(density=10.0, speed_mean=23.0, speed_std=2.0),
        ),
    )
    return SimConfig(scenario="free", traffic=traffic)


_BUILDERS = {"cut-in": _cut_in, "hard-brake": _hard_brake, "free": _free}


def scenario_config(name: str, **overrides: Any) -> SimConfig:
    """Default configuration of a scenario, with top-level fields replaced by ``overrides``."""
    if name not in _BUILDERS:
        raise ConfigError("scenario", name, f"one of {', '.join(SCENARIOS)}")
    cfg = _BUILDERS[name]()
    if overrides:
        allowed = {f.name for f in dataclasses.fields(SimConfig)}
        bad = sorted(set(overrides) - allowed)
        if bad:
            raise ConfigError(bad[0], overrides[bad[0]], f"a field of SimConfig: {sorted(allowed)}")
        cfg = dataclasses.replace(cfg, **overrides)
    return cfg


def scenario_for(name: str, duration: float | None = None) -> SimConfig:
    """:func:`scenario_config` of ``name`` lasting ``duration`` [s], or its own duration for
    None (a command's ``--duration`` left out)."""
    return scenario_config(name) if duration is None else scenario_config(name, duration=duration)
