"""Random valid configurations and the invariants every episode must keep.

Used by the fuzz test (tests/sim/test_fuzz.py, hypothesis) and ``benchmarks/fuzz.py``
(thousands of episodes): a valid configuration must never make ``reset`` or ``step``
raise, and in every step every active vehicle's state is finite and every active
vehicle that has not crashed is on the road (its body centre inside the carriageway, or
on the ramp where the ramp exists) with |heading| <= pi/2.
"""

from __future__ import annotations

import dataclasses
import traceback
from typing import Any

import numpy as np

from grdf.sim.collision import body_centres
from grdf.sim.config import (
    DriverModel,
    HardBrakeConfig,
    LaneTraffic,
    PlatoonConfig,
    RoadConfig,
    SimConfig,
    TrafficConfig,
)
from grdf.sim.reference import ReferenceController, ReferenceParams
from grdf.sim.simulator import Simulator

EDGE_TOLERANCE = 0.5  # [m] a body centre this far beyond the outer lane's edge is off the road
STATE = ("x", "y", "heading", "speed", "accel", "steering")


def random_draw(rng: np.random.Generator) -> dict[str, Any]:
    """Plain parameters of one random configuration (see :func:`config_from_draw`)."""
    lanes = int(rng.integers(2, 6))
    return {
        "lanes": lanes,
        "densities": [float(d) for d in rng.uniform(0.0, 60.0, lanes) * (rng.random(lanes) > 0.1)],
        "speeds": [float(s) for s in rng.uniform(10.0, 35.0, lanes)],
        "weights": [float(w) for w in rng.dirichlet(np.ones(3))],
        "platoon_size": int(rng.integers(1, 9)),
        "platoon_lane": int(rng.integers(0, lanes)),
        "start_x": float(rng.uniform(0.0, 1500.0)),
        "platoon_speed": float(rng.uniform(0.0, 35.0)),
        "ramp": bool(rng.random() < 0.6),
        "ramp_start": float(rng.uniform(0.0, 600.0)),
        "merge_offset": float(rng.uniform(0.0, 400.0)),
        "merge_length": float(rng.uniform(20.0, 800.0)),
        "ramp_flow": float(rng.uniform(0.0, 3.0)),
        "ramp_speed": float(rng.uniform(0.0, 30.0)),
        "hard_brake": bool(rng.random() < 0.3),
        "frequency": float(rng.choice([2.0, 3.0, 5.0, 10.0, 15.0, 30.0, 60.0])),
        "duration": float(rng.uniform(0.5, 6.0)),
        "highway_env": bool(rng.random() < 0.2),
        "capacity": int(rng.integers(9, 200)),
    }


def _hard_brake(enabled: bool, platoon_speed: float) -> HardBrakeConfig:
    """The default hard brake, its final speeds capped at the platoon's (it must brake)."""
    lo, hi = HardBrakeConfig().final_speed_range
    return HardBrakeConfig(enabled=enabled, final_speed_range=(min(lo, platoon_speed),
                                                               min(hi, platoon_speed)))


def config_from_draw(d: dict[str, Any]) -> SimConfig:
    """A valid :class:`SimConfig` from plain drawn parameters."""
    lanes = tuple(LaneTraffic(density=den, speed_mean=sp)
                  for den, sp in zip(d["densities"], d["speeds"]))
    merge_start = d["ramp_start"] + d["merge_offset"]
    road = RoadConfig(lanes_count=d["lanes"], ramp=d["ramp"], ramp_start=d["ramp_start"],
                      merge_start=merge_start, merge_length=d["merge_length"])
    size = d["platoon_size"]
    drivers = DriverModel.highway_env() if d["highway_env"] else DriverModel()
    b_max = drivers.emergency_decel  # nobody counts on braking beyond the limit
    styles = tuple(dataclasses.replace(s, forced_decel=min(s.forced_decel, b_max),
                                       max_braking_imposed=min(s.max_braking_imposed, b_max))
                   for s in TrafficConfig().styles)
    traffic = TrafficConfig(lanes=lanes, style_weights=tuple(d["weights"]),  # type: ignore[arg-type]
                            styles=styles, ramp_flow=d["ramp_flow"],  # type: ignore[arg-type]
                            ramp_speed=d["ramp_speed"], capacity=max(d["capacity"], size + 2))
    platoon = PlatoonConfig(size=size, lane=d["platoon_lane"], start_x=d["start_x"],
                            speed=d["platoon_speed"])
    return SimConfig(road=road, traffic=traffic, platoon=platoon,
                     hard_brake=_hard_brake(d["hard_brake"], d["platoon_speed"]), drivers=drivers,
                     frequency=d["frequency"], duration=d["duration"])


def violations(sim: Simulator) -> list[str]:
    """Broken invariants of the simulator's current state (empty when all hold)."""
    v, road = sim.v, sim.road
    act = v.active
    out = [f"non-finite {name}" for name in STATE if not np.isfinite(getattr(v, name)[act]).all()]
    if out:
        return out
    alive = act & ~v.crashed
    _, yc = body_centres(v.x, v.y, v.heading, v.length, v.rear_overhang)
    w = road.lane_width
    top = np.where(road.on_ramp(v.x), road.n_lanes - 0.5, road.lanes_count - 0.5) * w
    off = alive & ((yc < -0.5 * w - EDGE_TOLERANCE) | (yc > top + EDGE_TOLERANCE))
    if off.any():
        i = int(np.flatnonzero(off)[0])
        out.append(f"off the road: vehicle {int(v.vid[i])} at y = {yc[i]:.2f} m, x = {v.x[i]:.1f}")
    turned = alive & (np.abs(v.heading) > np.pi / 2)
    if turned.any():
        i = int(np.flatnonzero(turned)[0])
        out.append(f"|heading| = {abs(v.heading[i]):.2f} rad for vehicle {int(v.vid[i])}")
    return out


def check_episode(cfg: SimConfig, seed: int) -> list[str]:
    """Run one episode with the reference controller; every violation found, or the
    exception raised, as text (empty: the episode kept every invariant)."""
    try:
        sim = Simulator(cfg)
        ctl = ReferenceController(ReferenceParams(spacing=cfg.platoon.spacing,
                                                  reference_speed=cfg.platoon.speed))
        inp = sim.reset(seed)
        ctl.reset(inp, np.random.default_rng(seed))
        found = violations(sim)
        for _ in range(cfg.steps):
            if found:
                break
            sim.step(*ctl.act(inp))
            inp = sim.control_input()
            found = violations(sim)
        return [f"t = {sim.time:.2f} s: {f}" for f in found]
    except Exception as exc:  # noqa: BLE001 - the fuzzer reports any exception as a finding
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return [f"{type(exc).__name__}: {exc} ({where.filename}:{where.lineno})"]


def describe(d: dict[str, Any]) -> str:
    """One line reproducing a drawn configuration."""
    return repr({k: (round(v, 3) if isinstance(v, float) else v) for k, v in d.items()})


__all__ = ["random_draw", "config_from_draw", "violations", "check_episode", "describe"]
