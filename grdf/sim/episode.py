"""Run one episode with a platoon controller, record it and summarise it."""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grdf.errors import ConfigError
from grdf.sim.batch import SimulatorBatch
from grdf.sim.interface import ControlInput, PlatoonController
from grdf.sim.simulator import Commands, Event, Simulator

RECORDED = ("active", "kind", "vid", "x", "y", "heading", "speed", "accel", "lane", "target_lane",
            "crashed", "style", "length", "target_speed")


DECISIONS = "configurations"  # EpisodeLog.extra key: (time [s], configuration name, phase) rows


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


def decided_at(log: EpisodeLog, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The configuration name and phase a reorganising method had decided last at or before
    each of ``times`` (from ``log.extra[DECISIONS]``); "" where it had decided none yet."""
    rows = list(log.extra.get(DECISIONS, ()))
    decided = np.array([r[0] for r in rows], dtype=np.float64)
    last = np.searchsorted(decided, np.asarray(times, dtype=np.float64) + 1e-9, side="right") - 1
    names = np.array([*(r[1] for r in rows), ""], dtype=object)  # index -1: none yet
    phases = np.array([*(r[2] for r in rows), ""], dtype=object)
    return names[last], phases[last]


class _Recorder:
    """Collects one episode's per-step arrays and times."""

    def __init__(self, sim: Simulator, record: bool) -> None:
        self.sim = sim
        self.record = record
        self.frames: dict[str, list[np.ndarray]] = {k: [] for k in RECORDED}
        self.times = [sim.time]
        self.events: list[Event] | None = None  # frozen when the episode ends early
        self.snap()

    def snap(self) -> None:
        """Copy the recorded arrays of the current step."""
        if self.record:
            for k in RECORDED:
                self.frames[k].append(getattr(self.sim.v, k).copy())

    def log(self, seed: int | None, controller: PlatoonController) -> EpisodeLog:
        """The finished episode's log."""
        arrays = {k: np.stack(v) for k, v in self.frames.items()} if self.record else {}
        events = list(self.sim.events) if self.events is None else self.events
        return EpisodeLog(np.array(self.times), arrays, events,
                          self.sim.platoon.copy(), seed,
                          getattr(controller, "name", type(controller).__name__))


def _controller_rng(seed: int | None) -> np.random.Generator:
    """The controller's generator of the episode drawn from ``seed``."""
    return np.random.default_rng(None if seed is None else [seed, 1])


def run_episode(
    sim: Simulator,
    controller: PlatoonController,
    seed: int | None,
    record: bool = True,
    max_steps: int | None = None,
) -> EpisodeLog:
    """Reset ``sim`` with ``seed`` and drive it with ``controller`` to the end."""
    inp = sim.reset(seed)
    controller.reset(inp, _controller_rng(seed))
    steps = sim.config.steps if max_steps is None else max_steps
    rec = _Recorder(sim, record)
    for _ in range(steps):
        accel, steer = controller.act(inp)
        info = sim.step(accel, steer, getattr(controller, "target_lanes", None))
        inp = sim.control_input()
        rec.times.append(sim.time)
        rec.snap()
        if info.platoon_collision and sim.config.stop_on_platoon_collision:
            break
    return rec.log(seed, controller)


ActAll = Callable[[Sequence[PlatoonController], Sequence[ControlInput]],
                  Sequence[tuple[np.ndarray, np.ndarray]]]


def act_each(controllers: Sequence[PlatoonController], inputs: Sequence[ControlInput]
             ) -> list[tuple[np.ndarray, np.ndarray]]:  # fmt: skip
    """Every controller's ``act`` on its input, one after the other."""
    return [c.act(inp) for c, inp in zip(controllers, inputs)]


def run_batch(
    batch: SimulatorBatch,
    controllers: Sequence[PlatoonController],
    seeds: Sequence[int | None],
    record: bool = True,
    max_steps: int | None = None,
    act_all: ActAll = act_each,
) -> list[EpisodeLog]:
    """Run one episode per batch slot, episode ``b`` from ``seeds[b]`` driven by
    ``controllers[b]``, all stepped together; the logs equal :func:`run_episode`'s.

    ``act_all`` gives the running episodes' commands of one step from their controllers
    and inputs, each as its controller's ``act`` would (default :func:`act_each`;
    :func:`grdf.control.together.act_together` plans and tracks them together).
    An episode that ends early (a platoon crash with ``stop_on_platoon_collision``)
    stops being recorded and driven; the batch steps on until all have ended.
    """
    if len(controllers) != batch.size:
        raise ConfigError("controllers", f"{len(controllers)} controllers",
                          f"exactly {batch.size} (one per episode)")
    inputs = batch.reset(seeds)
    for ctl, inp, seed in zip(controllers, inputs, seeds):
        ctl.reset(inp, _controller_rng(seed))
    steps = batch.config.steps if max_steps is None else max_steps
    recs = [_Recorder(ep, record) for ep in batch.episodes]
    running = [True] * batch.size
    for _ in range(steps):
        live = [b for b in range(batch.size) if running[b]]
        acts = iter(act_all([controllers[b] for b in live], [inputs[b] for b in live]))
        commands: list[Commands | None] = [None] * batch.size
        for b in live:
            accel, steer = next(acts)
            commands[b] = (accel, steer, getattr(controllers[b], "target_lanes", None))
        infos = batch.step_driven(commands)
        inputs = batch.control_inputs()
        for b, (ep, info) in enumerate(zip(batch.episodes, infos)):
            if not running[b]:
                continue
            recs[b].times.append(ep.time)
            recs[b].snap()
            if info.platoon_collision and batch.config.stop_on_platoon_collision:
                running[b] = False
                recs[b].events = list(ep.events)
        if not any(running):
            break
    return [rec.log(seed, ctl) for rec, seed, ctl in zip(recs, seeds, controllers)]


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
