"""The traffic simulator: HDVs by IDM/MOBIL, CAVs by a controller, all as arrays."""

from __future__ import annotations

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
    free_at,
    initial_positions,
    place_hdvs,
    safe_speed,
)

MAX_SPEED = 40.0  # [m/s] highway-env Vehicle.MAX_SPEED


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

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.road = Road(config.road)
        self.dt = config.dt
        self.v = VehicleArrays.empty(config.traffic.capacity)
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
    def reset(self, seed: int | None = None) -> ControlInput:
        """Start a new episode drawn from ``seed``; returns the first control input."""
        cfg = self.config
        self.rng = np.random.default_rng(seed)
        self.v = VehicleArrays.empty(cfg.traffic.capacity)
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
        self._prev_lane = self.v.lane.copy()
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
        """Read-only snapshot for the platoon controller."""
        v, cfg = self.v, self.config
        return ControlInput(
            time=self.time, step=self.step_count, dt=self.dt, x=v.x, y=v.y,
            heading=v.heading, speed=v.speed, accel=v.accel, steering=v.steering,
            length=v.length, width=v.width, lane=v.lane, target_lane=v.target_lane,
            active=v.active, crashed=v.crashed, platoon=self.platoon,
            lanes_count=cfg.road.lanes_count, lane_width=cfg.road.lane_width,
            rear_overhang=cfg.platoon.rear_overhang, wheelbase=cfg.platoon.wheelbase,
        )

    # ------------------------------------------------------------------- step
    def _update_lanes(self) -> None:
        v = self.v
        v.lane = self.road.closest_lane(v.x, v.y)

    def step(
        self,
        cav_accel: np.ndarray,
        cav_steering: np.ndarray,
        cav_target_lane: np.ndarray | None = None,
    ) -> StepInfo:
        """Advance one step; CAV commands are given leader first."""
        cfg, v, road, dt = self.config, self.v, self.road, self.dt
        p = cfg.platoon
        events: list[Event] = []
        self._trigger_hard_brake(events)
        occ = lane_occupancy(v.x, v.y, v.active, road.lane_y, road.lane_width,
                             road.lane_x_min, road.lane_x_max)
        is_hdv = v.active & (v.kind == HDV) & ~v.crashed
        scripted = v.brake_decel != 0.0
        # --- abort conflicting lane changes (highway-env's rule)
        changing = np.flatnonzero(is_hdv & (v.target_lane != v.lane) & ~scripted)
        if changing.size > 1:
            abort = changing[abort_conflicting_changes(v, changing)]
            v.target_lane[abort] = v.lane[abort]
        # --- one neighbour table and one IDM batch for every slot, then MOBIL
        table = driver_table(v, occ)
        due = is_hdv & ~scripted & (v.timer > v.lane_change_delay) & (v.target_lane == v.lane)
        v.timer = np.where(due, 0.0, v.timer)
        due &= np.abs(v.speed) >= 1.0
        if due.any():
            new_target = np.where(due, mobil_from_table(v, road, table),
                                  v.target_lane)
            starters = np.flatnonzero(new_target != v.target_lane)
            v.target_lane = new_target
            if starters.size:
                self._cut_in_events(starters, events)
        # --- HDV commands (CAV slots are overwritten below)
        acc = idm_from_table(v, road, table)
        forced = scripted & (v.brake_decel > 0)
        if forced.any():
            braking = v.speed > v.brake_speed + 1e-9
            acc = np.where(forced, np.where(braking, -v.brake_decel, np.minimum(acc, 0.0)), acc)
        v.accel = acc
        v.steering = steering_cascade(v.y, v.heading, v.speed, road.lane_centre(v.target_lane),
                                      v.wheelbase)
        # --- CAV commands
        pl = self.platoon
        v.accel[pl] = clamp(np.asarray(cav_accel, dtype=float), -p.max_decel, p.max_accel)
        v.steering[pl] = clamp(np.asarray(cav_steering, dtype=float), -p.max_steering,
                               p.max_steering)
        if cav_target_lane is not None:
            v.target_lane[pl] = np.asarray(cav_target_lane, dtype=np.int64)
        # --- crashed vehicles stop (highway-env: a = -v, no steering); empty slots rest
        v.accel = np.where(v.crashed, -v.speed, np.where(v.active, v.accel, 0.0))
        v.steering = np.where(v.crashed | ~v.active, 0.0, v.steering)
        self._integrate(dt)
        self.time = (self.step_count + 1) * dt
        self.step_count += 1
        self._update_lanes()
        self._lane_change_events(events)
        hit = self._collisions(events)
        self._maintain_traffic()
        self._prev_lane = v.lane.copy()
        self.events.extend(events)
        return StepInfo(self.time, hit, events)

    def _integrate(self, dt: float) -> None:
        """Kinematic bicycle about the rear axle, explicit Euler in highway-env's order."""
        # Inactive slots have zero speed and acceleration, so updating every slot is harmless.
        v = self.v
        spd, hdg = v.speed, v.heading
        acc = np.where(spd > MAX_SPEED, np.minimum(v.accel, MAX_SPEED - spd), v.accel)
        # No reversing: a stopped car stays stopped (highway-env would back up slowly).
        v.accel = np.maximum(acc, -spd / dt)
        v.x = v.x + spd * np.cos(hdg) * dt
        v.y = v.y + spd * np.sin(hdg) * dt
        v.heading = hdg + spd * np.tan(v.steering) / np.maximum(v.wheelbase, 1e-3) * dt
        v.speed = np.maximum(spd + v.accel * dt, 0.0)
        v.timer = v.timer + dt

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

    def _lane_change_events(self, events: list[Event]) -> None:
        """An event for every HDV whose closest lane changed in this step."""
        v, road = self.v, self.road
        moved = np.flatnonzero(v.active & (v.kind == HDV) & (v.lane != self._prev_lane)
                               & (v.lane < road.lanes_count))
        if moved.size == 0:
            return
        v.ramp[moved] = False
        for i in moved:  # lane changes are rare events, not the step's hot path
            events.append(Event(self.time, "lane_change", int(v.vid[i]), -1,
                                f"from {int(self._prev_lane[i])} to {int(v.lane[i])}"))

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

    def _collisions(self, events: list[Event]) -> bool:
        v = self.v
        act = np.flatnonzero(v.active)
        i, j = find_collisions(v.x[act], v.y[act], v.heading[act], v.length[act], v.width[act],
                               v.rear_overhang[act])
        if i.size == 0:
            return False
        gi, gj = act[i], act[j]
        new = ~(v.crashed[gi] & v.crashed[gj])
        v.crashed[gi] = True
        v.crashed[gj] = True
        hit_platoon = False
        for a, b in zip(gi[new], gj[new]):
            events.append(Event(self.time, "collision", int(v.vid[a]), int(v.vid[b]),
                                f"kinds {int(v.kind[a])}-{int(v.kind[b])}"))
            if v.kind[a] == CAV or v.kind[b] == CAV:
                hit_platoon = True
        self.platoon_crashed |= hit_platoon
        return hit_platoon

    # ----------------------------------------------------------------- traffic
    def _maintain_traffic(self) -> None:
        cfg, v, rng, road = self.config, self.v, self.rng, self.road
        tr = cfg.traffic
        x_ref = float(v.x[self.platoon[0]])
        lo, hi = x_ref - tr.window_behind, x_ref + tr.window_ahead
        out = v.active & (v.kind == HDV) & ((v.x < lo) | (v.x > hi))
        if self._brake is not None:
            out[self._brake[0]] = False
        v.active[out] = False
        v.speed[out] = 0.0
        v.accel[out] = 0.0
        hdv_main = v.active & (v.kind == HDV) & (v.lane < road.lanes_count)
        counts = np.bincount(v.lane[hdv_main], minlength=road.lanes_count)
        span_km = (tr.window_behind + tr.window_ahead) / 1000.0
        u = rng.random(road.lanes_count)
        for k, lt in enumerate(tr.lanes):
            # Top up at most one vehicle per lane per step, with probability tied to deficit.
            deficit = lt.density * span_km - counts[k]
            if deficit <= 0 or u[k] > min(1.0, deficit) * 0.5:
                continue
            desired = float(draw_lane_speeds(rng, lt, 1)[0])
            ahead = desired < cfg.platoon.speed
            xs = hi - 1.0 if ahead else lo + 1.0
            if not free_at(v, v.lane, k, xs, tr.spawn_gap):
                continue
            sp = safe_speed(v, v.lane, k, xs, desired)
            self._next_vid = place_hdvs(v, rng, cfg, road, np.array([xs]), np.array([k]),
                                        np.array([desired]), np.array([sp]),
                                        np.zeros(1, dtype=bool), self._next_vid)
        if road.has_ramp and tr.ramp_flow > 0:
            self._ramp_pending += int(rng.poisson(tr.ramp_flow * self.dt))
            rc = cfg.road
            xs = max(rc.ramp_start, lo + 1.0)
            if self._ramp_pending > 0 and xs < rc.merge_end - 30.0:
                lane_r = road.lanes_count
                if free_at(v, v.lane, lane_r, xs, 15.0):
                    sp = safe_speed(v, v.lane, lane_r, xs, tr.ramp_speed)
                    self._next_vid = place_hdvs(
                        v, rng, cfg, road, np.array([xs]), np.array([lane_r]),
                        np.array([cfg.platoon.speed]), np.array([sp]), np.ones(1, dtype=bool),
                        self._next_vid, np.array([tr.ramp_aggressive_share]))
                    self._ramp_pending -= 1
            self._ramp_pending = min(self._ramp_pending, 5)
