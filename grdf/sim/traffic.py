"""Background traffic: initial placement, spawning at the window edges, ramp arrivals.

The simulator keeps a window ``[x_ref - window_behind, x_ref + window_ahead]`` around
the platoon's leader.  HDVs that leave it are removed; each main lane is topped up
towards its configured density by spawning at the front edge a driver slower than the
platoon (it will be caught up) or at the rear edge a faster one (it will catch up), so
the traffic around the platoon stays steady however long the episode.
"""

from __future__ import annotations

import numpy as np

from grdf.errors import ConfigError
from grdf.sim.config import LaneTraffic, SimConfig
from grdf.sim.road import Road
from grdf.sim.scene import Scene
from grdf.sim.state import HDV, VehicleArrays, draw_drivers, style_table

HDV_LENGTH = 5.0  # [m] highway-env Vehicle.LENGTH
HDV_WIDTH = 2.0  # [m]
HDV_WHEELBASE = 3.0  # [m]
HDV_REAR_OVERHANG = 1.0  # [m]


def lane_style_weights(cfg: SimConfig, lane: np.ndarray) -> np.ndarray:
    """Style weights (defensive, normal, aggressive) per lane index, shape (len(lane), 3).

    A lane's own ``style_weights`` override the traffic-wide ones; the ramp lane uses
    the traffic-wide weights (ramp arrivals get ``ramp_aggressive_share`` instead).
    """
    table = np.array(
        [lt.style_weights or cfg.traffic.style_weights for lt in cfg.traffic.lanes]
        + [cfg.traffic.style_weights],
        dtype=float,
    )
    return table[np.minimum(np.asarray(lane), cfg.road.lanes_count)]


def place_hdvs(
    v: VehicleArrays,
    rng: np.random.Generator,
    cfg: SimConfig,
    road: Road,
    x: np.ndarray,
    lane: np.ndarray,
    desired: np.ndarray,
    speed: np.ndarray,
    from_ramp: np.ndarray,
    next_vid: int,
    aggressive_share: np.ndarray | None = None,
) -> int:
    """Activate HDVs in free slots at (x, lane) with drawn drivers; returns the next id."""
    slots = v.free_slots(x.size)
    n = slots.size
    if n == 0:
        return next_vid
    x, lane, desired, speed, from_ramp = x[:n], lane[:n], desired[:n], speed[:n], from_ramp[:n]
    styles = cfg.traffic.styles
    style = np.empty(n, dtype=np.int64)
    params: dict[str, np.ndarray] = {}
    weights = lane_style_weights(cfg, lane)
    if aggressive_share is not None:
        a = aggressive_share[:n]
        weights = np.where(from_ramp[:, None],
                           np.stack([(1 - a) * 0.25, (1 - a) * 0.75, a], axis=1), weights)
    # One draw per distinct weight vector, in a fixed order, so the seed fixes the result.
    if n == 1:  # the usual spawn: one group, no need to sort rows
        keys, inverse = weights, np.zeros(1, dtype=np.int64)
    else:
        keys, inverse = np.unique(weights, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
    for k in range(keys.shape[0]):
        sel = np.flatnonzero(inverse == k)
        st, pr = draw_drivers(rng, sel.size, styles, keys[k])
        style[sel] = st
        for name, arr in pr.items():
            params.setdefault(name, np.empty(n))[sel] = arr
    target = np.minimum(desired * params["desired_speed_factor"], cfg.road.speed_limit)
    v.vid[slots] = np.arange(next_vid, next_vid + n)
    write_hdvs(v, slots, road, x, road.lane_centre(lane), np.zeros(n), lane,
               np.minimum(speed, target), target, from_ramp, style, params)
    return next_vid + n


_PER_VEHICLE = ("comfort_acc_max", "comfort_acc_min", "jam_distance", "gap_offset",
                "time_headway", "delta",
                "politeness", "min_acc_gain", "max_braking_imposed", "lane_change_delay",
                "forced_decel", "forced_gap", "forced_below", "forced_patience")


def write_hdvs(
    v: VehicleArrays, slots: np.ndarray, road: Road, x: np.ndarray, y: np.ndarray,
    heading: np.ndarray, lane: np.ndarray, speed: np.ndarray, target_speed: np.ndarray,
    from_ramp: np.ndarray, style: np.ndarray, params: dict[str, np.ndarray],
    length: np.ndarray | float = HDV_LENGTH, width: np.ndarray | float = HDV_WIDTH,
) -> None:
    """Write HDVs with the given state and driver parameters into ``slots`` (their ids
    must be set by the caller)."""
    v.active[slots] = True
    v.kind[slots] = HDV
    v.x[slots] = x
    v.y[slots] = y
    v.heading[slots] = heading
    v.length[slots] = length
    v.rear_overhang[slots] = HDV_REAR_OVERHANG * np.asarray(length) / HDV_LENGTH
    v.refresh_centres(slots)
    v.target_speed[slots] = target_speed
    v.speed[slots] = speed
    v.accel[slots] = 0.0
    v.steering[slots] = 0.0
    v.width[slots] = width
    v.wheelbase[slots] = HDV_WHEELBASE * np.asarray(length) / HDV_LENGTH
    v.lane[slots] = lane
    v.target_lane[slots] = lane
    v.crashed[slots] = False
    v.crashed_at[slots] = np.inf
    v.ramp[slots] = from_ramp
    v.style[slots] = style
    for name in _PER_VEHICLE:
        getattr(v, name)[slots] = params[name]
    # highway-env starts the MOBIL timer at (sum(position) * pi) % delay.
    v.timer[slots] = ((x + road.lane_centre(lane)) * np.pi) % v.lane_change_delay[slots]
    v.brake_decel[slots] = 0.0
    v.brake_speed[slots] = 0.0
    v.held[slots] = 0.0


def place_scene(v: VehicleArrays, cfg: SimConfig, road: Road, scene: Scene, next_vid: int) -> int:
    """Activate the scene's HDVs with their styles' mean parameters (no random spread);
    returns the next id.  Raises ConfigError for a lane or style the road does not have
    or more vehicles than free slots."""
    cars = scene.vehicles
    slots = v.free_slots(len(cars))
    if slots.size < len(cars):
        raise ConfigError("scene.vehicles", f"{len(cars)} vehicles",
                          f"at most {slots.size} (traffic.capacity minus the platoon)")
    if not cars:
        return next_vid
    names = [s.name for s in cfg.traffic.styles]
    for k, car in enumerate(cars):
        if car.style not in names:
            raise ConfigError(f"scene.vehicles[{k}].style", car.style, f"one of {names}")
        if car.lane is not None and not 0 <= car.lane < road.lanes_count:
            raise ConfigError(f"scene.vehicles[{k}].lane", car.lane,
                              f"an integer in [0, {road.lanes_count - 1}]")
    col = {f: np.array([getattr(car, f) for car in cars], dtype=object)
           for f in ("x", "y", "lane", "heading", "speed", "target_speed", "delta", "timer",
                     "length", "width")}
    style = np.array([names.index(car.style) for car in cars], dtype=np.int64)
    table = style_table(cfg.traffic.styles)
    params = {name: table[name][style].astype(float) for name in _PER_VEHICLE if name != "delta"}
    params["delta"] = np.array([cfg.traffic.styles[s].delta if car.delta is None else car.delta
                                for s, car in zip(style, cars)], dtype=float)
    x = col["x"].astype(float)
    y = np.array([car.y if car.y is not None else road.lane_width * (car.lane or 0)
                  for car in cars], dtype=float)
    speed = col["speed"].astype(float)
    target = np.array([car.speed if car.target_speed is None else car.target_speed
                       for car in cars], dtype=float)
    length = col["length"].astype(float)
    v.vid[slots] = np.arange(next_vid, next_vid + len(cars))
    write_hdvs(v, slots, road, x, y, col["heading"].astype(float), road.closest_lane(x, y),
               speed, np.minimum(target, cfg.road.speed_limit), np.zeros(len(cars), dtype=bool),
               style, params, length, col["width"].astype(float))
    given = np.array([car.timer is not None for car in cars])
    v.timer[slots[given]] = [car.timer for car in cars if car.timer is not None]
    return next_vid + len(cars)


def draw_lane_speeds(rng: np.random.Generator, lt: LaneTraffic, n: int) -> np.ndarray:
    """Desired speeds of ``n`` drivers of one lane, N(mean, std) clipped to [5, 40] m/s."""
    return np.clip(lt.speed_mean + lt.speed_std * rng.standard_normal(n), 5.0, 40.0)


def initial_positions(
    rng: np.random.Generator, density: float, x_lo: float, x_hi: float, min_gap: float
) -> np.ndarray:
    """Positions of a Poisson-like stream of the given density [veh/km] on [x_lo, x_hi].

    Gaps are ``min_gap + Exp(mean = 1000/density - min_gap)``, started at a random phase.
    An empty interval (``x_hi <= x_lo``, e.g. a merge zone behind the traffic window)
    holds no vehicle.
    """
    if density <= 0 or x_hi <= x_lo:
        return np.zeros(0)
    # (the mean gap is capped at 1000 km, so that vanishing densities stay finite)
    mean = min(max(1000.0 / density - min_gap, 0.5), 1.0e6)
    n_max = int((x_hi - x_lo) / min_gap) + 2
    gaps = min_gap + rng.exponential(mean, size=n_max)
    xs = x_lo + rng.random() * gaps[0] + np.cumsum(gaps) - gaps[0]
    return xs[xs <= x_hi]


def lane_quota(cfg: SimConfig) -> np.ndarray:
    """The number of HDVs each main lane should hold in the traffic window [-]: its
    density [veh/km] times the window's length [km]."""
    tr = cfg.traffic
    span_km = (tr.window_behind + tr.window_ahead) / 1000.0
    return np.array([lt.density for lt in tr.lanes], dtype=float) * span_km


def lanes_to_top_up(quota: np.ndarray, counts: np.ndarray, u: np.ndarray) -> list[int]:
    """The main lanes that try to spawn a vehicle in this step: those holding fewer than
    their ``quota``, each with probability half its deficit (at most 1/2), decided by
    its uniform draw ``u``.  (A few lanes: plain floats, the doubles of the array form
    ``(quota - counts > 0) & ~(u > minimum(1, quota - counts) / 2)``.)"""
    lanes = []
    for k, (q, c, x) in enumerate(zip(quota.tolist(), counts.tolist(), u.tolist())):
        deficit = q - c
        if deficit > 0 and not x > min(1.0, deficit) * 0.5:
            lanes.append(k)
    return lanes


# Safe insertion (SUMO inserts a vehicle only where it is safe for it and its follower):
# each of the two must be able to shed its closing speed on the other by braking no
# harder than INSERT_DECEL within the bumper gap beyond INSERT_JAM.
INSERT_DECEL = 2.0  # [m/s^2] a comfortable braking, well below every style's b
INSERT_JAM = 5.0  # [m] highway-env's jam distance s0


def insertion_speed(v: VehicleArrays, members: np.ndarray, x: float, desired: float,
                    min_gap: float, stop_at: float = np.inf) -> float | None:
    """Speed at which an HDV of the default size can enter at rear axle ``x`` among
    ``members`` of one lane, or None where it cannot.

    Both bumper gaps, to the leader and to the follower, must be at least ``min_gap``.
    The speed is ``desired``, lowered so that the newcomer can shed its closing speed on
    the leader (dv^2 / (2 INSERT_DECEL) <= gap - INSERT_JAM); None when the follower
    could not shed its own closing speed on the newcomer at that speed in the same way
    (a newcomer is never put in faster than it wants to go: IDM would brake it hard).
    ``stop_at``: the x of a standing obstacle ahead (the end of the ramp), a leader too.
    """
    m = np.flatnonzero(members)
    xm = v.x[m]
    front_rear = x - HDV_REAR_OVERHANG
    ahead, behind = m[xm > x], m[xm <= x]
    v_hi, v_lo = desired, 0.0
    room = stop_at - (front_rear + HDV_LENGTH)
    if np.isfinite(room):
        v_hi = min(v_hi, float(np.sqrt(2.0 * INSERT_DECEL * max(room - INSERT_JAM, 0.0))))
    if ahead.size:
        j = ahead[np.argmin(v.x[ahead])]
        gap = v.x[j] - v.rear_overhang[j] - (front_rear + HDV_LENGTH)
        if gap < min_gap:
            return None
        v_hi = min(v_hi, float(v.speed[j]) + np.sqrt(2.0 * INSERT_DECEL * max(gap - INSERT_JAM, 0.0)))
    if behind.size:
        j = behind[np.argmax(v.x[behind])]
        gap = front_rear - (v.x[j] - v.rear_overhang[j] + v.length[j])
        if gap < min_gap:
            return None
        v_lo = float(v.speed[j]) - np.sqrt(2.0 * INSERT_DECEL * max(gap - INSERT_JAM, 0.0))
    if v_lo > v_hi:
        return None
    return float(max(v_hi, 0.0))
