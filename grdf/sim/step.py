"""One simulation step of one or many episodes that share vehicle arrays."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from grdf import libm
from grdf.sim.collision import find_collisions
from grdf.sim.config import DriverModel
from grdf.sim.drivers import (
    Centres,
    abort_conflicting_changes,
    driver_table,
    idm_commands,
    mobil_from_table,
    occupancy,
    steering_cascade,
    vehicle_lanes,
)
from grdf.sim.events import Event, StepInfo
from grdf.sim.idm import clamp
from grdf.sim.neighbours import LaneOccupancy
from grdf.sim.road import Road
from grdf.sim.state import CAV, HDV, VehicleArrays

if TYPE_CHECKING:
    from grdf.sim.simulator import Simulator

MAX_SPEED = 40.0  # [m/s] highway-env Vehicle.MAX_SPEED
Commands = tuple[np.ndarray, np.ndarray, "np.ndarray | None"]  # accel, steering, target lane


def step_episodes(
    v: VehicleArrays,
    prev_lane: np.ndarray,
    group: np.ndarray | None,
    episodes: Sequence[Simulator],
    commands: Sequence[Commands],
) -> list[StepInfo]:
    """Advance episodes that share the vehicle arrays ``v`` by one step.

    Episode ``b`` holds the slots ``b * C : (b + 1) * C`` of ``v`` (C its capacity) and
    ``group`` says which episode every slot belongs to (None for a single episode).
    Everything per vehicle (neighbours, IDM, MOBIL, steering, integration, collisions)
    runs once over all slots; what is per episode (scripted brakes, events, traffic
    upkeep) runs per episode, so each episode evolves exactly as it would alone.
    """
    first = episodes[0]
    road, dt, cfg = first.road, first.dt, first.config
    cap = first.v.capacity
    events: list[list[Event]] = [[] for _ in episodes]
    for ep, ev in zip(episodes, events):
        ep.trigger_hard_brake(ev)
    starters = hdv_commands(v, road, group, cfg.drivers, dt)
    for b, local in _by_episode(starters, cap, len(episodes)):
        episodes[b].cut_in_events(local, events[b])
    apply_cav_commands(v, cap, episodes, commands)
    # --- crashed vehicles stop, without steering; empty slots rest
    stop = (np.full(v.capacity, cfg.drivers.emergency_decel) if cfg.drivers.wreck_skid
            else v.speed)  # highway-env: a = -v
    v.accel[:] = np.where(v.crashed, -stop, np.where(v.active, v.accel, 0.0))
    v.steering[:] = np.where(v.crashed | ~v.active, 0.0, v.steering)
    integrate(v, dt)
    for ep in episodes:
        ep.time = (ep.step_count + 1) * dt
        ep.step_count += 1
    v.lane[:] = vehicle_lanes(v, road, Centres(v.xc, v.yc))
    _lane_change_events(v, prev_lane, road, cap, episodes, events)
    hits = _collisions(v, group, cap, episodes, events)
    maintain_traffic(v, cap, episodes, events)
    prev_lane[:] = v.lane
    infos = []
    for b, ep in enumerate(episodes):
        ep.events.extend(events[b])
        infos.append(StepInfo(ep.time, hits[b], events[b]))
    return infos


def apply_cav_commands(v: VehicleArrays, cap: int, episodes: Sequence[Simulator],
                       commands: Sequence[Commands]) -> None:
    """Clamp the CAV commands of all episodes to the actuator limits and write them."""
    pcfg = episodes[0].config.platoon
    pl = np.concatenate([b * cap + ep.platoon for b, ep in enumerate(episodes)])
    acc = np.concatenate([np.asarray(c[0], dtype=float).reshape(-1) for c in commands])
    steer = np.concatenate([np.asarray(c[1], dtype=float).reshape(-1) for c in commands])
    v.accel[pl] = clamp(acc, -pcfg.max_decel, pcfg.max_accel)
    v.steering[pl] = clamp(steer, -pcfg.max_steering, pcfg.max_steering)
    for b, (ep, (_, _, target)) in enumerate(zip(episodes, commands)):
        if target is not None:
            v.target_lane[b * cap + ep.platoon] = np.asarray(target, dtype=np.int64)


def _lane_change_events(v: VehicleArrays, prev_lane: np.ndarray, road: Road, cap: int,
                        episodes: Sequence[Simulator], events: list[list[Event]]) -> None:
    """A "lane_change" event for every HDV whose lane changed (rare: a loop is fine)."""
    moved = np.flatnonzero(v.active & (v.kind == HDV) & (v.lane != prev_lane)
                           & (v.lane < road.lanes_count))
    if moved.size:
        v.ramp[moved] = False
        for i in moved:
            b = int(i) // cap
            events[b].append(Event(episodes[b].time, "lane_change", int(v.vid[i]), -1,
                                   f"from {int(prev_lane[i])} to {int(v.lane[i])}"))


def maintain_traffic(v: VehicleArrays, cap: int, episodes: Sequence[Simulator],
                     events: list[list[Event]]) -> None:
    """Remove the HDVs that left their episode's window and the wrecks whose clearing
    time is up (vectorised over all episodes), then let each episode top its lanes up
    from its own generator."""
    first = episodes[0]
    tr, lanes = first.config.traffic, first.road.lanes_count
    n = len(episodes)
    slot_episode = np.arange(n * cap) // cap
    x_ref = v.x[slot_episode * cap + np.repeat([ep.platoon[0] for ep in episodes], cap)]
    hdv = v.active & (v.kind == HDV)
    out = hdv & ((v.x < x_ref - tr.window_behind) | (v.x > x_ref + tr.window_ahead))
    for b, ep in enumerate(episodes):
        s = ep.scripted_slot
        if s is not None:  # the scripted braking car stays, wherever it is
            out[b * cap + s] = False
    clear_time = first.config.drivers.wreck_clear_time
    if np.isfinite(clear_time) and v.crashed.any():
        now = np.repeat([ep.time for ep in episodes], cap)
        cleared = np.flatnonzero(hdv & v.crashed & (now - v.crashed_at >= clear_time - 1e-9))
        for i in cleared:  # rare: one event each
            events[int(i) // cap].append(Event(float(now[i]), "cleared", int(v.vid[i]), -1,
                                               "wreck removed"))
        out[cleared] = True
    v.active[out] = False
    v.speed[out] = 0.0
    v.accel[out] = 0.0
    v.crashed[out] = False
    hdv_main = v.active & (v.kind == HDV) & (v.lane < lanes)
    counts = np.bincount(slot_episode[hdv_main] * lanes + v.lane[hdv_main],
                         minlength=n * lanes).reshape(n, lanes)
    for b, ep in enumerate(episodes):
        ep.top_up_traffic(counts[b])


def _by_episode(slots: np.ndarray, cap: int, n: int) -> list[tuple[int, np.ndarray]]:
    """Split global slot indices into (episode, local slots) for the non-empty episodes."""
    if slots.size == 0:
        return []
    if n == 1:
        return [(0, slots)]
    b = slots // cap
    return [(int(k), slots[b == k] - int(k) * cap) for k in np.unique(b)]


def _abort_conflicts(v: VehicleArrays, c: Centres, group: np.ndarray | None,
                     movable: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """highway-env's abort rule: every vehicle changing lane, CAVs too, makes the HDVs
    (``movable``) changing into the same lane just behind it abort; returns the mask of
    those that aborted (they, like cars still changing, skip MOBIL in this step) and
    the slots still changing lane."""
    all_changing = np.flatnonzero(v.active & (v.target_lane != v.lane))
    changing = all_changing[movable[all_changing]]
    aborted = np.zeros(v.capacity, dtype=bool)
    if changing.size and all_changing.size > 1:
        abort = changing[abort_conflicting_changes(v, c, changing, group, all_changing)]
        v.target_lane[abort] = v.lane[abort]
        aborted[abort] = True
        all_changing = all_changing[~aborted[all_changing]]
    return aborted, all_changing


def hdv_commands(v: VehicleArrays, road: Road, group: np.ndarray | None, model: DriverModel,
                 dt: float) -> np.ndarray:
    """Set every HDV's acceleration, steering and target lane for this step (car
    following, MOBIL and forced changes, highway-env's abort rule, scripted hard brakes);
    returns the slots that start a lane change.  Only the driving (active, uncrashed)
    HDVs are computed; every other slot gets zero commands, which the caller replaces
    (CAV commands, wrecks skidding, empty slots resting)."""
    c = Centres(v.xc, v.yc)  # refreshed by the last move or placement
    is_hdv = v.active & (v.kind == HDV) & ~v.crashed
    scripted = v.brake_decel != 0.0
    aborted, changing = _abort_conflicts(v, c, group, is_hdv & ~scripted)
    # --- MOBIL for the deciders, then car following, on one sorted lane occupancy
    me = np.flatnonzero(is_hdv)
    occ = occupancy(v, road, c, group, model, changing)
    starters = _mobil_step(v, road, occ, c, model, me, scripted[me] | aborted[me])
    # --- longitudinal and lateral commands
    acc = idm_commands(v, road, occ, c, model, me)
    braking = v.brake_decel[me] > 0
    if braking.any():
        above = v.speed[me] > v.brake_speed[me] + 1e-9
        acc = np.where(braking, np.where(above, -v.brake_decel[me], np.minimum(acc, 0.0)), acc)
    v.accel[:] = 0.0
    v.accel[me] = acc
    v.steering[:] = 0.0
    v.steering[me] = steering_cascade(v.y[me], v.heading[me], v.speed[me],
                                      road.lane_centre(v.target_lane[me]), v.wheelbase[me],
                                      dt=dt, max_heading=model.max_heading)
    return starters


def _mobil_step(v: VehicleArrays, road: Road, occ: LaneOccupancy, c: Centres,
                model: DriverModel, me: np.ndarray, held: np.ndarray) -> np.ndarray:
    """MOBIL for the HDVs ``me`` whose decision timer is due, except the ``held`` ones
    (scripted or just aborted); resets their timers, sets their target lanes and returns
    the slots that start a lane change."""
    lane = v.lane[me]
    due = ~held & (v.timer[me] > v.lane_change_delay[me]) & (v.target_lane[me] == lane)
    v.timer[me[due]] = 0.0
    due &= np.abs(v.speed[me]) >= 1.0
    if np.isfinite(model.settle_offset) and due.any():  # settled in its lane first
        due &= np.abs(c.y[me] - road.lane_centre(lane)) <= model.settle_offset
    if not due.any():
        return np.zeros(0, dtype=np.int64)
    d = me[due]  # the driver table of the deciders only
    new_target = mobil_from_table(v, road, driver_table(v, occ, c, d), model, d)
    starters = d[new_target != v.target_lane[d]]
    v.target_lane[d] = new_target
    return starters


def integrate(v: VehicleArrays, dt: float) -> None:
    """Kinematic bicycle about the rear axle, explicit Euler in highway-env's order (one
    compiled loop, :func:`grdf.sim.driving_kernel.integrate_loop`, when numba is there:
    the same doubles as :func:`integrate_numpy`)."""
    from grdf import jit

    if not jit.JIT:
        return integrate_numpy(v, dt)
    from grdf.sim.driving_kernel import integrate_loop

    integrate_loop((v.x, v.y, v.heading, v.speed, v.accel, v.steering),
                   (v.wheelbase, v.length, v.rear_overhang, v.xc, v.yc),
                   (v.timer, v.held, v.forced_below, v.target_speed), float(dt), MAX_SPEED)
    return None


def integrate_numpy(v: VehicleArrays, dt: float) -> None:
    """:func:`integrate` in NumPy steps (its reference)."""
    # Inactive slots have zero speed and acceleration, so updating every slot is harmless.
    spd, hdg = v.speed.copy(), v.heading.copy()
    acc = np.where(spd > MAX_SPEED, np.minimum(v.accel, MAX_SPEED - spd), v.accel)
    # No reversing: a stopped car stays stopped (highway-env would back up slowly).
    v.accel[:] = np.maximum(acc, -spd / dt)
    v.x += spd * np.cos(hdg) * dt
    v.y += spd * np.sin(hdg) * dt
    v.heading += spd * libm.tan(v.steering) / np.maximum(v.wheelbase, 1e-3) * dt
    v.refresh_centres()
    v.speed[:] = np.maximum(spd + v.accel * dt, 0.0)
    v.timer += dt
    v.held[:] = np.where(v.speed < v.forced_below * v.target_speed, v.held + dt, 0.0)


def _collisions(
    v: VehicleArrays,
    group: np.ndarray | None,
    cap: int,
    episodes: Sequence[Simulator],
    events: list[list[Event]],
) -> list[bool]:
    """Mark crashed vehicles, record collision events; per episode, whether a platoon
    vehicle was hit in this step."""
    hits = [False] * len(episodes)
    act = np.flatnonzero(v.active)
    i, j = find_collisions(v.x[act], v.y[act], v.heading[act], v.length[act], v.width[act],
                           v.rear_overhang[act], None if group is None else group[act],
                           settled=v.crashed[act])
    if i.size == 0:
        return hits
    gi, gj = act[i], act[j]
    new = ~(v.crashed[gi] & v.crashed[gj])
    for s in np.concatenate([gi, gj]):
        if not v.crashed[s]:
            v.crashed_at[s] = episodes[int(s) // cap].time
    v.crashed[gi] = True
    v.crashed[gj] = True
    for a, b in zip(gi[new], gj[new]):
        k = int(a) // cap
        events[k].append(Event(episodes[k].time, "collision", int(v.vid[a]), int(v.vid[b]),
                               f"kinds {int(v.kind[a])}-{int(v.kind[b])}"))
        if v.kind[a] == CAV or v.kind[b] == CAV:
            hits[k] = True
    for k, ep in enumerate(episodes):
        ep.platoon_crashed |= hits[k]
    return hits
