"""Run one episode with a platoon controller, record it and summarise it."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grdf.sim.interface import PlatoonController
from grdf.sim.simulator import Event, Simulator

RECORDED = ("active", "kind", "vid", "x", "y", "heading", "speed", "accel", "lane", "target_lane",
            "crashed")


@dataclass
class EpisodeLog:
    """Per-step arrays of every slot (shape (T+1, capacity)) and the event list."""

    time: np.ndarray
    arrays: dict[str, np.ndarray]
    events: list[Event]
    platoon: np.ndarray
    seed: int | None
    controller: str
    extra: dict[str, Any] = field(default_factory=dict)

    def digest(self) -> str:
        """SHA-256 of all recorded arrays: equal digests mean bit-identical episodes."""
        h = hashlib.sha256()
        for k in RECORDED:
            h.update(np.ascontiguousarray(self.arrays[k]).tobytes())
        h.update(repr(self.events).encode())
        return h.hexdigest()

    def platoon_series(self, name: str) -> np.ndarray:
        """(T+1, n) array of one recorded quantity for the platoon vehicles."""
        return self.arrays[name][:, self.platoon]


def run_episode(
    sim: Simulator,
    controller: PlatoonController,
    seed: int | None,
    record: bool = True,
    max_steps: int | None = None,
) -> EpisodeLog:
    """Reset ``sim`` with ``seed`` and drive it with ``controller`` to the end."""
    inp = sim.reset(seed)
    controller.reset(inp, np.random.default_rng(None if seed is None else [seed, 1]))
    steps = sim.config.steps if max_steps is None else max_steps
    frames: dict[str, list[np.ndarray]] = {k: [] for k in RECORDED}
    times = [sim.time]

    def snap() -> None:
        for k in RECORDED:
            frames[k].append(getattr(sim.v, k).copy())

    if record:
        snap()
    for _ in range(steps):
        accel, steer = controller.act(inp)
        info = sim.step(accel, steer, getattr(controller, "target_lanes", None))
        inp = sim.control_input()
        times.append(sim.time)
        if record:
            snap()
        if info.platoon_collision and sim.config.stop_on_platoon_collision:
            break
    arrays = {k: np.stack(v) for k, v in frames.items()} if record else {}
    return EpisodeLog(np.array(times), arrays, list(sim.events), sim.platoon.copy(), seed,
                      getattr(controller, "name", type(controller).__name__))


def summarise(log: EpisodeLog) -> dict[str, Any]:
    """Headline numbers of one recorded episode."""
    pl = log.platoon
    a = log.arrays
    act = a["active"]
    hdv = act & (a["kind"] == 0)
    platoon_lane = int(a["lane"][0, pl[0]])
    lane_changes = [e for e in log.events if e.kind == "lane_change"]
    into = [e for e in lane_changes if e.detail.endswith(f"to {platoon_lane}")]
    collisions = [e for e in log.events if e.kind == "collision"]
    platoon_ids = set(int(i) for i in a["vid"][0, pl])
    pc = [e for e in collisions if e.vid in platoon_ids or e.other in platoon_ids]
    speeds_hdv = np.where(hdv, a["speed"], np.nan)
    return {
        "seed": log.seed,
        "controller": log.controller,
        "duration": float(log.time[-1]),
        "collisions": len(collisions),
        "platoon_collisions": len(pc),
        "first_platoon_collision_time": pc[0].time if pc else None,
        "hdv_lane_changes": len(lane_changes),
        "hdv_lane_changes_into_platoon_lane": len(into),
        "cut_ins": sum(e.kind == "cut_in" for e in log.events),
        "mean_platoon_speed": float(np.mean(a["speed"][:, pl])),
        "mean_hdv_speed": float(np.nanmean(speeds_hdv)) if hdv.any() else float("nan"),
        "mean_hdv_count": float(hdv.sum(axis=1).mean()),
    }
