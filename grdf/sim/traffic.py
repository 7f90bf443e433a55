"""Background traffic: initial placement, spawning at the window edges, ramp arrivals.

The simulator keeps a window ``[x_ref - window_behind, x_ref + window_ahead]`` around
the platoon's leader.  HDVs that leave it are removed; each main lane is topped up
towards its configured density by spawning at the front edge a driver slower than the
platoon (it will be caught up) or at the rear edge a faster one (it will catch up), so
the traffic around the platoon stays steady however long the episode.
"""

from __future__ import annotations

import numpy as np

from grdf.sim.config import LaneTraffic, SimConfig
from grdf.sim.road import Road
from grdf.sim.state import HDV, VehicleArrays, draw_drivers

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
    v.active[slots] = True
    v.kind[slots] = HDV
    v.vid[slots] = np.arange(next_vid, next_vid + n)
    v.x[slots] = x
    v.y[slots] = road.lane_centre(lane)
    v.heading[slots] = 0.0
    v.target_speed[slots] = np.minimum(desired * params["desired_speed_factor"], cfg.road.speed_limit)
    v.speed[slots] = np.minimum(speed, v.target_speed[slots])
    v.accel[slots] = 0.0
    v.steering[slots] = 0.0
    v.length[slots] = HDV_LENGTH
    v.width[slots] = HDV_WIDTH
    v.wheelbase[slots] = HDV_WHEELBASE
    v.rear_overhang[slots] = HDV_REAR_OVERHANG
    v.lane[slots] = lane
    v.target_lane[slots] = lane
    v.crashed[slots] = False
    v.ramp[slots] = from_ramp
    v.style[slots] = style
    for name in ("comfort_acc_max", "comfort_acc_min", "jam_distance", "time_headway", "delta",
                 "politeness", "min_acc_gain", "max_braking_imposed", "lane_change_delay",
                 "forced_decel", "forced_time", "forced_gap", "forced_below"):
        getattr(v, name)[slots] = params[name]
    # highway-env starts the MOBIL timer at (sum(position) * pi) % delay.
    v.timer[slots] = ((x + road.lane_centre(lane)) * np.pi) % v.lane_change_delay[slots]
    v.brake_decel[slots] = 0.0
    v.brake_speed[slots] = 0.0
    return next_vid + n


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


# Safe insertion (SUMO inserts a vehicle only where it is safe for it and its follower):
# each of the two must be able to shed its closing speed on the other by braking no
# harder than INSERT_DECEL within the bumper gap beyond INSERT_JAM.
INSERT_DECEL = 2.0  # [m/s^2] a comfortable braking, well below every style's b
INSERT_JAM = 5.0  # [m] highway-env's jam distance s0


def lane_members(v: VehicleArrays, road: Road, lane: int) -> np.ndarray:
    """Active vehicles that occupy ``lane``: their body centre is on it (within half a
    lane width + 1 m of its centre line) or they are changing into it."""
    off = 0.5 * v.length - v.rear_overhang
    yc = v.y + off * np.sin(v.heading)
    near = np.abs(yc - road.lane_width * lane) <= 0.5 * road.lane_width + 1.0
    return v.active & (near | (v.target_lane == lane))


def insertion_speed(v: VehicleArrays, members: np.ndarray, x: float, desired: float,
                    min_gap: float) -> float | None:
    """Speed at which an HDV of the default size can enter at rear axle ``x`` among
    ``members`` of one lane, or None where it cannot.

    Both bumper gaps, to the leader and to the follower, must be at least ``min_gap``.
    The speed is ``desired``, lowered so that the newcomer can shed its closing speed on
    the leader (dv^2 / (2 INSERT_DECEL) <= gap - INSERT_JAM); None when the follower
    could not shed its own closing speed on the newcomer at that speed in the same way
    (a newcomer is never put in faster than it wants to go: IDM would brake it hard).
    """
    m = np.flatnonzero(members)
    xm = v.x[m]
    front_rear = x - HDV_REAR_OVERHANG
    ahead, behind = m[xm > x], m[xm <= x]
    v_hi, v_lo = desired, 0.0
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
