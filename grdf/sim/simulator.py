"""The traffic simulator: HDVs by IDM/MOBIL, CAVs by a controller, all as arrays."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from grdf.sim.collision import find_collisions
from grdf.sim.config import SimConfig
from grdf.sim.drivers import (
    abort_conflicting_changes,
    driver_table,
    idm_from_table,
    mobil_from_table,
    steering_cascade,
)
from grdf.sim.idm import clamp
from grdf.sim.interface import ControlInput
from grdf.sim.neighbours import lane_occupancy
from grdf.sim.road import Road
from grdf.sim.state import CAV, HDV, VehicleArrays
from grdf.sim.traffic import (
    draw_lane_speeds,
    initial_positions,
    insertion_speed,
    lane_members,
    place_hdvs,
)

MAX_SPEED = 40.0  # [m/s] highway-env Vehicle.MAX_SPEED
RAMP_SPAWN_GAP = 10.0  # [m] bumper gaps a ramp arrival needs (the ramp queue is slow)


class Event(NamedTuple):
    """Something that happened during an episode."""

    time: float  # [s]
    kind: str  # "collision", "lane_change", "cut_in", "hard_brake"
    vid: int  # vehicle id (first vehicle for collisions)
    other: int  # second vehicle id, or -1
    detail: str  # e.g. "between 0-1", "ahead", "from 2 to 1"


class StepInfo(NamedTuple):
    """What one ``step`` did."""

    time: float  # [s] after the step
    platoon_collision: bool  # a platoon vehicle collided in this step
    events: list[Event]


class Simulator:
    """A multi-lane highway with background HDVs and one platoon of CAVs.

    ``reset(seed)`` draws a new episode; ``step(accel, steering)`` advances it by one
    step with the given commands for the platoon (leader first).  One seed fixes the
    episode bit for bit.
    """

    def __init__(self, config: SimConfig, _block: tuple[VehicleArrays, np.ndarray] | None = None
                 ) -> None:
        self.config = config
        self.road = Road(config.road)
        self.dt = config.dt
        # Slots of this episode: its own arrays, or (for a SimulatorBatch) views into the
        # batch's arrays (``_block`` = (vehicles, previous lanes)), updated in place.
        if _block is None:
            _block = (VehicleArrays.empty(config.traffic.capacity),
                      np.zeros(config.traffic.capacity, dtype=np.int64))
        self.v, self._prev_lane = _block
        self.platoon = np.arange(config.platoon.size, dtype=np.int64)
        self.rng = np.random.default_rng(0)
        self.time = 0.0
        self.step_count = 0
        self.events: list[Event] = []
        self.platoon_crashed = False
        self._next_vid = 0
        self._ramp_pending = 0
        self._brake: tuple[int, float, float, float] | None = None  # (slot, t, decel, v_end)

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | np.random.Generator | None = None) -> ControlInput:
        """Start a new episode drawn from ``seed`` (or from a Generator, which the episode
        then draws from); returns the first control input."""
        cfg = self.config
        self.rng = np.random.default_rng(seed)
        self.v.clear()
        self.time = 0.0
        self.step_count = 0
        self.events = []
        self.platoon_crashed = False
        self._ramp_pending = 0
        self._brake = None
        self._place_platoon()
        self._place_initial_traffic()
        if cfg.hard_brake.enabled:
            self._place_braking_vehicle()
        self._update_lanes()
        self._prev_lane[:] = self.v.lane
        return self.control_input()

    def _place_platoon(self) -> None:
        p = self.config.platoon
        v, n = self.v, p.size
        idx = self.platoon
        v.active[idx] = True
        v.kind[idx] = CAV
        v.vid[idx] = np.arange(n)
        v.x[idx] = p.start_x - p.spacing * np.arange(n)
        v.y[idx] = self.road.lane_centre(np.full(n, p.lane))
        v.speed[idx] = p.speed
        v.target_speed[idx] = p.speed
        v.length[idx] = p.length
        v.width[idx] = p.width
        v.wheelbase[idx] = p.wheelbase
        v.rear_overhang[idx] = p.rear_overhang
        v.lane[idx] = p.lane
        v.target_lane[idx] = p.lane
        v.style[idx] = -1
        # CAVs as seen by HDVs' MOBIL (the *judging* driver's IDM constants are used there).
        v.comfort_acc_max[idx] = 3.0
        v.comfort_acc_min[idx] = -5.0
        v.jam_distance[idx] = 5.0
        v.time_headway[idx] = 1.5
        v.delta[idx] = 4.0
        v.lane_change_delay[idx] = 1.0
        self._next_vid = n

    def _place_initial_traffic(self) -> None:
        cfg, rng, road = self.config, self.rng, self.road
        p = cfg.platoon
        x_ref = p.start_x
        lo, hi = x_ref - cfg.traffic.window_behind, x_ref + cfg.traffic.window_ahead
        xs_all, lanes_all, des_all = [], [], []
        x_last = p.start_x - p.spacing * (p.size - 1)
        for k, lt in enumerate(cfg.traffic.lanes):
            xs = initial_positions(rng, lt.density, lo, hi, min_gap=12.0)
            if k == p.lane:
                keep = (xs < x_last - p.length - 15.0) | (xs > x_ref + p.length + p.clear_ahead)
                xs = xs[keep]
            else:  # nobody overlapping the platoon's bodies in neighbouring lanes at t = 0
                keep = (xs < x_last - p.length - 2.0) | (xs > x_ref + p.length + 2.0)
                xs = xs[keep]
            xs_all.append(xs)
            lanes_all.append(np.full(xs.size, k))
            des_all.append(draw_lane_speeds(rng, lt, xs.size))
        x = np.concatenate(xs_all)
        lane = np.concatenate(lanes_all).astype(np.int64)
        desired = np.concatenate(des_all)
        # Start every HDV at a speed its gap to the vehicle ahead in its lane allows.
        speed = desired.copy()
        for k in range(road.lanes_count):
            sel = np.flatnonzero(lane == k)
            order = sel[np.argsort(x[sel])]
            gaps = np.diff(x[order]) - 5.0
            cap = np.append(np.maximum(gaps - 5.0, 0.0) / 1.5, np.inf)
            speed[order] = np.minimum(speed[order], cap)
        self._next_vid = place_hdvs(self.v, rng, cfg, road, x, lane, desired, speed,
                                    np.zeros(x.size, dtype=bool), self._next_vid)
        if road.has_ramp and cfg.traffic.ramp_flow > 0:
            rc = cfg.road
            dens = 1000.0 * cfg.traffic.ramp_flow / max(cfg.traffic.ramp_speed, 1.0)
            xr = initial_positions(rng, min(dens, 80.0), max(rc.ramp_start, lo),
                                   min(rc.merge_end - 15.0, hi), min_gap=12.0)
            n = xr.size
            share = np.full(n, cfg.traffic.ramp_aggressive_share)
            self._next_vid = place_hdvs(
                self.v, rng, cfg, road, xr, np.full(n, road.lanes_count, dtype=np.int64),
                np.full(n, cfg.platoon.speed), np.full(n, cfg.traffic.ramp_speed),
                np.ones(n, dtype=bool), self._next_vid, share)

    def _place_braking_vehicle(self) -> None:
        cfg, v, rng = self.config, self.v, self.rng
        hb, p = cfg.hard_brake, cfg.platoon
        x0 = p.start_x + p.length + hb.gap
        lane_m = v.active & (v.kind == HDV) & (v.lane == p.lane)
        # Clear the platoon's lane between the leader and a bit beyond the braking car.
        clear = lane_m & (v.x > p.start_x) & (v.x < x0 + 30.0)
        v.active[clear] = False
        v.speed[clear] = 0.0
        self._next_vid = place_hdvs(
            v, rng, cfg, self.road, np.array([x0]), np.array([p.lane]), np.array([p.speed]),
            np.array([p.speed]), np.zeros(1, dtype=bool), self._next_vid)
        slot = int(np.flatnonzero(v.vid == self._next_vid - 1)[0])
        v.target_speed[slot] = p.speed
        v.speed[slot] = p.speed
        t0 = rng.uniform(*hb.time_range)
        dec = rng.uniform(*hb.decel_range)
        v_end = rng.uniform(*hb.final_speed_range)
        v.brake_decel[slot] = -1.0  # marks "scripted, no lane changes" before the brake
        self._brake = (slot, float(t0), float(dec), float(v_end))

    # ------------------------------------------------------------ observation
    def control_input(self) -> ControlInput:
        """Snapshot for the platoon controller (copies: the simulator updates in place)."""
        v, cfg = self.v, self.config
        return ControlInput(
            time=self.time, step=self.step_count, dt=self.dt, x=v.x.copy(), y=v.y.copy(),
            heading=v.heading.copy(), speed=v.speed.copy(), accel=v.accel.copy(),
            steering=v.steering.copy(), length=v.length.copy(), width=v.width.copy(),
            lane=v.lane.copy(), target_lane=v.target_lane.copy(), active=v.active.copy(),
            crashed=v.crashed.copy(), platoon=self.platoon,
            lanes_count=cfg.road.lanes_count, lane_width=cfg.road.lane_width,
            rear_overhang=cfg.platoon.rear_overhang, wheelbase=cfg.platoon.wheelbase,
            vid=v.vid.copy(),
        )

    # ------------------------------------------------------------------- step
    def _update_lanes(self) -> None:
        v = self.v
        v.lane[:] = self.road.closest_lane(v.x, v.y)

    def step(
        self,
        cav_accel: np.ndarray,
        cav_steering: np.ndarray,
        cav_target_lane: np.ndarray | None = None,
    ) -> StepInfo:
        """Advance one step; CAV commands are given leader first."""
        return step_episodes(self.v, self._prev_lane, None, [self],
                             [(cav_accel, cav_steering, cav_target_lane)])[0]

    def _trigger_hard_brake(self, events: list[Event]) -> None:
        if self._brake is None:
            return
        slot, t0, dec, v_end = self._brake
        if self.time + 1e-9 >= t0 and self.v.active[slot]:
            self.v.brake_decel[slot] = dec
            self.v.brake_speed[slot] = v_end
            self.v.target_speed[slot] = max(v_end, 0.1)
            self.v.target_lane[slot] = self.v.lane[slot]
            events.append(Event(self.time, "hard_brake", int(self.v.vid[slot]), -1,
                                f"decel {dec:.2f} m/s^2 to {v_end:.2f} m/s"))
            self._brake = None

    def _cut_in_events(self, starters: np.ndarray, events: list[Event]) -> None:
        """A "cut_in" event for every HDV that starts a lane change into a lane of platoon
        members either between two of them or with a bumper gap < 20 m ahead of the
        frontmost one there (the moment it starts, so that a cut-in ending in a crash
        before the lane line is crossed still counts)."""
        v, pl = self.v, self.platoon
        for i in starters:  # rare events
            lane_new = int(v.target_lane[i])
            members = pl[(v.lane[pl] == lane_new) & v.active[pl]]
            if members.size == 0:
                continue
            members = members[np.argsort(-v.x[members])]
            xs = v.x[members]
            head = members[0]
            front_gap = (v.x[i] - v.rear_overhang[i]) - (
                xs[0] - v.rear_overhang[head] + v.length[head])
            detail = ""
            if v.x[i] > xs[0] and front_gap < 20.0:
                detail = f"ahead of {int(v.vid[head])}, gap {front_gap:.1f} m"
            else:
                between = np.flatnonzero((xs[1:] < v.x[i]) & (v.x[i] < xs[:-1]))
                if between.size:
                    a = int(between[0])
                    detail = f"between {int(v.vid[members[a]])}-{int(v.vid[members[a + 1]])}"
            if detail:
                events.append(Event(self.time, "cut_in", int(v.vid[i]), -1, detail))

    # ----------------------------------------------------------------- traffic
    def _top_up_traffic(self, counts: np.ndarray) -> None:
        """Spawn HDVs at the window's edges and from the ramp, drawing from this episode's
        generator; ``counts`` are the HDVs now on each main lane (the window upkeep of all
        episodes is :func:`maintain_traffic`)."""
        cfg, v, rng, road = self.config, self.v, self.rng, self.road
        tr = cfg.traffic
        x_ref = float(v.x[self.platoon[0]])
        v_ref = float(v.speed[self.platoon[0]])
        lo, hi = x_ref - tr.window_behind, x_ref + tr.window_ahead
        span_km = (tr.window_behind + tr.window_ahead) / 1000.0
        u = rng.random(road.lanes_count)
        for k, lt in enumerate(tr.lanes):
            # Top up at most one vehicle per lane per step, with probability tied to deficit.
            deficit = lt.density * span_km - counts[k]
            if deficit <= 0 or u[k] > min(1.0, deficit) * 0.5:
                continue
            desired = float(draw_lane_speeds(rng, lt, 1)[0])
            # Slower drivers enter ahead (the window will catch them up), faster ones
            # behind, judged against the window's own speed (its leader's).
            ahead = desired < v_ref
            xs = hi - 1.0 if ahead else lo + 1.0
            sp = insertion_speed(v, lane_members(v, road, k), xs, desired, tr.spawn_gap)
            if sp is None:
                continue
            self._next_vid = place_hdvs(v, rng, cfg, road, np.array([xs]), np.array([k]),
                                        np.array([desired]), np.array([sp]),
                                        np.zeros(1, dtype=bool), self._next_vid)
        if road.has_ramp and tr.ramp_flow > 0:
            self._ramp_pending += int(rng.poisson(tr.ramp_flow * self.dt))
            rc = cfg.road
            xs = max(rc.ramp_start, lo + 1.0)
            if self._ramp_pending > 0 and xs < rc.merge_end - 30.0:
                lane_r = road.lanes_count
                sp = insertion_speed(v, lane_members(v, road, lane_r) & road.on_ramp(v.x),
                                     xs, tr.ramp_speed, RAMP_SPAWN_GAP)
                if sp is not None:
                    self._next_vid = place_hdvs(
                        v, rng, cfg, road, np.array([xs]), np.array([lane_r]),
                        np.array([cfg.platoon.speed]), np.array([sp]), np.ones(1, dtype=bool),
                        self._next_vid, np.array([tr.ramp_aggressive_share]))
                    self._ramp_pending -= 1
            self._ramp_pending = min(self._ramp_pending, 5)


# ---------------------------------------------------------------------- the step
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
    road, dt, pcfg = first.road, first.dt, first.config.platoon
    cap = first.v.capacity
    events: list[list[Event]] = [[] for _ in episodes]
    for ep, ev in zip(episodes, events):
        ep._trigger_hard_brake(ev)
    starters = hdv_commands(v, road, group)
    for b, local in _by_episode(starters, cap, len(episodes)):
        episodes[b]._cut_in_events(local, events[b])
    # --- CAV commands, all episodes at once
    pl = np.concatenate([b * cap + ep.platoon for b, ep in enumerate(episodes)])
    acc = np.concatenate([np.asarray(c[0], dtype=float).reshape(-1) for c in commands])
    steer = np.concatenate([np.asarray(c[1], dtype=float).reshape(-1) for c in commands])
    v.accel[pl] = clamp(acc, -pcfg.max_decel, pcfg.max_accel)
    v.steering[pl] = clamp(steer, -pcfg.max_steering, pcfg.max_steering)
    for b, (ep, (_, _, target)) in enumerate(zip(episodes, commands)):
        if target is not None:
            v.target_lane[b * cap + ep.platoon] = np.asarray(target, dtype=np.int64)
    # --- crashed vehicles stop (highway-env: a = -v, no steering); empty slots rest
    v.accel[:] = np.where(v.crashed, -v.speed, np.where(v.active, v.accel, 0.0))
    v.steering[:] = np.where(v.crashed | ~v.active, 0.0, v.steering)
    integrate(v, dt)
    for ep in episodes:
        ep.time = (ep.step_count + 1) * dt
        ep.step_count += 1
    v.lane[:] = road.closest_lane(v.x, v.y)
    # --- lane changes of HDVs (rare events: a loop over them is not the hot path)
    moved = np.flatnonzero(v.active & (v.kind == HDV) & (v.lane != prev_lane)
                           & (v.lane < road.lanes_count))
    if moved.size:
        v.ramp[moved] = False
        for i in moved:
            b = int(i) // cap
            events[b].append(Event(episodes[b].time, "lane_change", int(v.vid[i]), -1,
                                   f"from {int(prev_lane[i])} to {int(v.lane[i])}"))
    hits = _collisions(v, group, cap, episodes, events)
    maintain_traffic(v, cap, episodes)
    prev_lane[:] = v.lane
    infos = []
    for b, ep in enumerate(episodes):
        ep.events.extend(events[b])
        infos.append(StepInfo(ep.time, hits[b], events[b]))
    return infos


def maintain_traffic(v: VehicleArrays, cap: int, episodes: Sequence[Simulator]) -> None:
    """Remove the HDVs that left their episode's window (vectorised over all episodes),
    then let each episode top its lanes up from its own generator."""
    first = episodes[0]
    tr, lanes = first.config.traffic, first.road.lanes_count
    n = len(episodes)
    slot_episode = np.arange(n * cap) // cap
    x_ref = v.x[slot_episode * cap + np.repeat([ep.platoon[0] for ep in episodes], cap)]
    out = v.active & (v.kind == HDV) & ((v.x < x_ref - tr.window_behind)
                                        | (v.x > x_ref + tr.window_ahead))
    for b, ep in enumerate(episodes):
        if ep._brake is not None:  # the scripted braking car stays, wherever it is
            out[b * cap + ep._brake[0]] = False
    v.active[out] = False
    v.speed[out] = 0.0
    v.accel[out] = 0.0
    hdv_main = v.active & (v.kind == HDV) & (v.lane < lanes)
    counts = np.bincount(slot_episode[hdv_main] * lanes + v.lane[hdv_main],
                         minlength=n * lanes).reshape(n, lanes)
    for b, ep in enumerate(episodes):
        ep._top_up_traffic(counts[b])


def _by_episode(slots: np.ndarray, cap: int, n: int) -> list[tuple[int, np.ndarray]]:
    """Split global slot indices into (episode, local slots) for the non-empty episodes."""
    if slots.size == 0:
        return []
    if n == 1:
        return [(0, slots)]
    b = slots // cap
    return [(int(k), slots[b == k] - int(k) * cap) for k in np.unique(b)]


def hdv_commands(v: VehicleArrays, road: Road, group: np.ndarray | None) -> np.ndarray:
    """Set every HDV's acceleration, steering and target lane for this step (IDM, MOBIL,
    highway-env's abort rule, scripted hard brakes); returns the slots that start a
    lane change.  CAV slots get values too; the caller overwrites them."""
    occ = lane_occupancy(v.x, v.y, v.active, road.lane_y, road.lane_width,
                         road.lane_x_min, road.lane_x_max, group=group)
    is_hdv = v.active & (v.kind == HDV) & ~v.crashed
    scripted = v.brake_decel != 0.0
    # --- abort conflicting lane changes (highway-env's rule)
    # Every vehicle changing lane, CAVs too, makes HDVs changing into the same lane
    # abort; an HDV that aborts, like one still changing, skips MOBIL in this step.
    all_changing = np.flatnonzero(v.active & (v.target_lane != v.lane))
    changing = all_changing[is_hdv[all_changing] & ~scripted[all_changing]]
    aborted = np.zeros(v.capacity, dtype=bool)
    if changing.size and all_changing.size > 1:
        abort = changing[abort_conflicting_changes(v, changing, group, all_changing)]
        v.target_lane[abort] = v.lane[abort]
        aborted[abort] = True
    # --- one neighbour table and one IDM batch for every slot, then MOBIL
    table = driver_table(v, occ)
    due = (is_hdv & ~scripted & ~aborted & (v.timer > v.lane_change_delay)
           & (v.target_lane == v.lane))
    v.timer[due] = 0.0
    due &= np.abs(v.speed) >= 1.0
    starters = np.zeros(0, dtype=np.int64)
    if due.any():
        new_target = np.where(due, mobil_from_table(v, road, table), v.target_lane)
        starters = np.flatnonzero(new_target != v.target_lane)
        v.target_lane[:] = new_target
    # --- longitudinal and lateral commands
    acc = idm_from_table(v, road, table)
    forced = scripted & (v.brake_decel > 0)
    if forced.any():
        braking = v.speed > v.brake_speed + 1e-9
        acc = np.where(forced, np.where(braking, -v.brake_decel, np.minimum(acc, 0.0)), acc)
    v.accel[:] = acc
    v.steering[:] = steering_cascade(v.y, v.heading, v.speed, road.lane_centre(v.target_lane),
                                     v.wheelbase)
    return starters


def integrate(v: VehicleArrays, dt: float) -> None:
    """Kinematic bicycle about the rear axle, explicit Euler in highway-env's order."""
    # Inactive slots have zero speed and acceleration, so updating every slot is harmless.
    spd, hdg = v.speed.copy(), v.heading.copy()
    acc = np.where(spd > MAX_SPEED, np.minimum(v.accel, MAX_SPEED - spd), v.accel)
    # No reversing: a stopped car stays stopped (highway-env would back up slowly).
    v.accel[:] = np.maximum(acc, -spd / dt)
    v.x += spd * np.cos(hdg) * dt
    v.y += spd * np.sin(hdg) * dt
    v.heading += spd * np.tan(v.steering) / np.maximum(v.wheelbase, 1e-3) * dt
    v.speed[:] = np.maximum(spd + v.accel * dt, 0.0)
    v.timer += dt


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
