"""The traffic simulator: HDVs by IDM/MOBIL, CAVs by a controller, all as arrays."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from grdf.errors import ConfigError, shown
from grdf.sim.config import SimConfig
from grdf.sim.drivers import Centres, lane_members, vehicle_lanes
from grdf.sim.events import Event, StepInfo, cut_in_detail
from grdf.sim.interface import ControlInput
from grdf.sim.road import Road
from grdf.sim.scene import Scene
from grdf.sim.state import CAV, VehicleArrays
from grdf.sim.step import Commands, step_episodes
from grdf.sim.traffic import (
    HDV_LENGTH,
    HDV_REAR_OVERHANG,
    INSERT_DECEL,
    INSERT_JAM,
    draw_lane_speeds,
    initial_positions,
    insertion_speed,
    lane_quota,
    lanes_to_top_up,
    place_hdvs,
    place_scene,
)

__all__ = ["Commands", "Event", "Simulator", "Slots", "StepInfo", "check_commands"]

RAMP_SPAWN_GAP = 10.0  # [m] bumper gaps a ramp arrival needs (the ramp queue is slow)


def check_commands(cav_accel: object, cav_steering: object, cav_target_lane: object,
                   n: int, lanes: int, prefix: str = "") -> None:
    """Raise :class:`ConfigError` (field ``prefix`` + the argument's name) unless the
    acceleration and steering commands are ``n`` finite numbers each and the target lanes
    (if not None) ``n`` integers in [0, lanes) (``lanes``: the road's, ramp included)."""
    # (a handful of values: Python's loops over tolist() beat NumPy's calls on them)
    for name, value in (("cav_accel", cav_accel), ("cav_steering", cav_steering)):
        x = np.asarray(value)
        if (x.size != n or x.dtype.kind not in "iuf"
                or not all(map(math.isfinite, x.ravel().tolist()))):  # NaN, +-inf
            raise ConfigError(prefix + name, shown(value), f"{n} finite numbers, one per CAV "
                              "(leader first)")
    if cav_target_lane is None:
        return
    t = np.asarray(cav_target_lane)
    if (t.size != n or t.dtype.kind not in "iu"
            or not all(0 <= k < lanes for k in t.ravel().tolist())):
        raise ConfigError(prefix + "cav_target_lane", shown(cav_target_lane),
                          f"{n} integer lanes in [0, {lanes - 1}], one per CAV, or None")


class Slots(NamedTuple):
    """The vehicle slots an episode runs in: its own arrays, or views into a batch's."""

    vehicles: VehicleArrays
    prev_lane: np.ndarray  # lane of every slot after the previous step


class Simulator:
    """A multi-lane highway with background HDVs and one platoon of CAVs.

    ``reset(seed)`` draws a new episode (``reset(seed, scene=...)`` starts it from given
    vehicles); ``step(accel, steering)`` advances it by one step with the given commands
    for the platoon (leader first).  One seed fixes the episode bit for bit.

    ``slots``: where the episode's vehicles live; by default its own arrays, for a
    :class:`~grdf.sim.batch.SimulatorBatch` views into the batch's arrays, updated in place.
    """

    def __init__(self, config: SimConfig, slots: Slots | None = None) -> None:
        self.config = config
        self.road = Road(config.road)
        self.dt = config.dt
        if slots is None:
            cap = config.traffic.capacity
            slots = Slots(VehicleArrays.empty(cap), np.zeros(cap, dtype=np.int64))
        self.v, self.prev_lane = slots
        self.platoon = np.arange(config.platoon.size, dtype=np.int64)
        self.rng = np.random.default_rng(0)
        self.time = 0.0
        self.step_count = 0
        self.events: list[Event] = []
        self.platoon_crashed = False
        self._next_vid = 0
        self._ramp_pending = [0, 0]  # arrivals waiting at the two ramp entrances
        self._brake: tuple[int, float, float, float] | None = None  # (slot, t, decel, v_end)
        self._lane_quota = lane_quota(config)

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | np.random.Generator | None = None,
              scene: Scene | None = None) -> ControlInput:
        """Start a new episode drawn from ``seed`` (or from a Generator, which the episode
        then draws from); returns the first control input.  With ``scene`` its vehicles
        replace the initial background traffic (:mod:`grdf.sim.scene`)."""
        cfg = self.config
        self.rng = np.random.default_rng(seed)
        self.v.clear()
        self.time = 0.0
        self.step_count = 0
        self.events = []
        self.platoon_crashed = False
        self._ramp_pending = [0, 0]
        self._brake = None
        self._place_platoon()
        if cfg.hard_brake.enabled:
            self._place_braking_vehicle()
        if scene is None:
            self._place_initial_traffic()
        else:
            self._next_vid = place_scene(self.v, cfg, self.road, scene, self._next_vid)
            if not scene.platoon:
                self.v.active[self.platoon] = False  # the window stays at platoon.start_x
        v = self.v
        v.refresh_centres()
        v.lane[:] = vehicle_lanes(v, self.road, Centres(v.xc, v.yc))
        v.target_lane[v.active] = v.lane[v.active]
        self.prev_lane[:] = v.lane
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
        clear_to = p.clear_ahead
        if cfg.hard_brake.enabled:  # the braking car's lane is clear up to beyond it
            clear_to = max(clear_to, cfg.hard_brake.gap + p.length + 30.0)
        for k, lt in enumerate(cfg.traffic.lanes):
            xs = initial_positions(rng, lt.density, lo, hi, min_gap=12.0)
            if k == p.lane:
                keep = (xs < x_last - p.length - 15.0) | (xs > x_ref + p.length + clear_to)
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
            # slow enough to stop at the ramp's end (comfortably, as an insertion)
            room = np.maximum(rc.merge_end - xr - HDV_LENGTH - INSERT_JAM, 0.0)
            speed = np.minimum(cfg.traffic.ramp_speed, np.sqrt(2.0 * INSERT_DECEL * room))
            self._next_vid = place_hdvs(
                self.v, rng, cfg, road, xr, np.full(n, road.lanes_count, dtype=np.int64),
                np.full(n, cfg.platoon.speed), speed, np.ones(n, dtype=bool), self._next_vid,
                share)

    def _place_braking_vehicle(self) -> None:
        cfg, v, rng = self.config, self.v, self.rng
        hb, p = cfg.hard_brake, cfg.platoon
        x0 = p.start_x + p.length + hb.gap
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
    def step(
        self,
        cav_accel: np.ndarray,
        cav_steering: np.ndarray,
        cav_target_lane: np.ndarray | None = None,
    ) -> StepInfo:
        """Advance one step; CAV commands are given leader first (:func:`check_commands`
        says what they may be)."""
        check_commands(cav_accel, cav_steering, cav_target_lane, self.platoon.size,
                       self.road.n_lanes)
        return step_episodes(self.v, self.prev_lane, None, [self],
                             [(cav_accel, cav_steering, cav_target_lane)])[0]

    @property
    def scripted_slot(self) -> int | None:
        """Slot of the car whose hard brake is still to come (it stays in the window)."""
        return None if self._brake is None else self._brake[0]

    def trigger_hard_brake(self, events: list[Event]) -> None:
        """Start the scripted hard brake when its time has come (Case 2)."""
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

    def cut_in_events(self, starters: np.ndarray, events: list[Event]) -> None:
        """A "cut_in" event for every HDV of ``starters`` (slots starting a lane change)
        that changes into a lane of platoon members between two of them or with a bumper
        gap under 20 m ahead of the frontmost one there (counted when it starts, so that a
        cut-in ending in a crash before the lane line still counts)."""
        for i in starters:  # rare events
            detail = cut_in_detail(self.v, self.platoon, int(i))
            if detail:
                events.append(Event(self.time, "cut_in", int(self.v.vid[i]), -1, detail))

    # ----------------------------------------------------------------- traffic
    def top_up_traffic(self, counts: np.ndarray) -> None:
        """Spawn HDVs at the window's edges and from the ramp, drawing from this episode's
        generator; ``counts`` are the HDVs now on each main lane (the window upkeep of all
        episodes is :func:`grdf.sim.step.maintain_traffic`)."""
        cfg, v, rng, road = self.config, self.v, self.rng, self.road
        tr = cfg.traffic
        x_ref = float(v.x[self.platoon[0]])
        v_ref = float(v.speed[self.platoon[0]])
        lo, hi = x_ref - tr.window_behind, x_ref + tr.window_ahead
        u = rng.random(road.lanes_count)
        # At most one vehicle per lane per step, with probability tied to the deficit.
        for k in lanes_to_top_up(self._lane_quota, counts, u):
            lt = tr.lanes[k]
            desired = float(draw_lane_speeds(rng, lt, 1)[0])
            # Slower drivers enter ahead (the window will catch them up), faster ones
            # behind, judged against the window's own speed (its leader's).
            ahead = desired < v_ref
            xs = hi - 1.0 if ahead else lo + 1.0
            sp = self._insertion_speed(k, xs, desired, tr.spawn_gap)
            if sp is None:
                continue
            self._next_vid = place_hdvs(v, rng, cfg, road, np.array([xs]), np.array([k]),
                                        np.array([desired]), np.array([sp]),
                                        np.zeros(1, dtype=bool), self._next_vid)
        if road.has_ramp and tr.ramp_flow > 0:
            self._ramp_arrivals(lo, hi, v_ref)

    def _lane_members(self, lane: int) -> np.ndarray:
        """:func:`~grdf.sim.drivers.lane_members` on the body centres the last move or
        placement refreshed."""
        v = self.v
        return lane_members(v, self.road, lane, self.config.drivers, Centres(v.xc, v.yc))

    def _insertion_speed(self, lane: int, x: float, desired: float, min_gap: float,
                         stop_at: float = np.inf, ramp_only: bool = False) -> float | None:
        """:func:`~grdf.sim.traffic.insertion_speed` among the members of ``lane`` (only
        where the ramp exists with ``ramp_only``): one compiled loop
        (:func:`grdf.sim.traffic_kernel.insertion_loop`) when numba is there, the same
        speed."""
        from grdf import jit

        v, road = self.v, self.road
        if not jit.JIT:
            members = self._lane_members(lane)
            if ramp_only:
                members &= road.on_ramp(v.x)
            return insertion_speed(v, members, x, desired, min_gap, stop_at)
        from grdf.sim import traffic_kernel as tk

        rc = road.config
        c = np.array([x, desired, min_gap, stop_at, lane, road.lane_width,
                      float(self.config.drivers.blinker), float(ramp_only), rc.ramp_start,
                      rc.merge_end, HDV_REAR_OVERHANG, HDV_LENGTH, INSERT_DECEL, INSERT_JAM],
                     dtype=float)  # fmt: skip
        sp = tk.insertion_loop((v.active, v.x, v.yc, v.target_lane.astype(np.int64, copy=False)),
                               (v.rear_overhang, v.length, v.speed), c)
        return None if math.isnan(sp) else sp

    def _ramp_arrivals(self, lo: float, hi: float, v_ref: float) -> None:
        """Ramp vehicles entering the window, at two entrances: the ramp's own start when
        the window covers it (Poisson, ``ramp_flow``), and the window's front edge when
        it lies on the ramp: the ramp holds ramp_flow / ramp_speed vehicles per metre, and
        a window moving at v_ref overtakes them at rate ramp_flow (v_ref - ramp_speed) /
        ramp_speed (a steady ramp flow seen from the moving window)."""
        cfg, v, rng, road = self.config, self.v, self.rng, self.road
        tr, rc = cfg.traffic, cfg.road
        v_r = max(tr.ramp_speed, 1.0)
        rates = (tr.ramp_flow, tr.ramp_flow * max(v_ref - v_r, 0.0) / v_r)
        where = (rc.ramp_start + 1.0, hi - 1.0)
        usable = (lo <= rc.ramp_start, rc.ramp_start < hi - 1.0 < rc.merge_end - 30.0)
        arrivals = (rng.poisson(rates[0] * self.dt), rng.poisson(rates[1] * self.dt))
        lane_r = road.lanes_count
        for k in range(2):
            self._ramp_pending[k] = min(self._ramp_pending[k] + int(arrivals[k]), 5)
            if self._ramp_pending[k] == 0 or not usable[k]:
                continue
            xs = where[k]
            sp = self._insertion_speed(lane_r, xs, tr.ramp_speed, RAMP_SPAWN_GAP, rc.merge_end,
                                       ramp_only=True)
            if sp is None:
                continue
            self._next_vid = place_hdvs(
                v, rng, cfg, road, np.array([xs]), np.array([lane_r]),
                np.array([cfg.platoon.speed]), np.array([sp]), np.ones(1, dtype=bool),
                self._next_vid, np.array([tr.ramp_aggressive_share]))
            self._ramp_pending[k] -= 1
