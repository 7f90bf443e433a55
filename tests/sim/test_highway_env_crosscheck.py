"""Cross-check of grdf's traffic model against highway-env's ``IDMVehicle``.

grdf reimplements highway-env's IDM (``IDMVehicle.acceleration``), MOBIL
(``change_lane_policy`` / ``mobil``), neighbour rule (``Road.neighbour_vehicles`` with
``on_lane(margin=1)``) and steering cascade vectorised with NumPy.  These tests build
the same states in both simulators and compare:

- IDM: accelerations on random pairs agree to 1e-9 (relative 1e-12 for the huge values
  at distances below ``not_zero``'s eps);
- MOBIL: lane-change decisions on random multi-vehicle states on a 3-lane road agree
  for every vehicle;
- trajectories: short runs of a few IDM/MOBIL vehicles through grdf's real
  ``Simulator.step`` and highway-env's ``road.act(); road.step(dt)`` agree to rounding
  when nobody changes lane, and within a measured tolerance during lane changes, where
  the two bicycle models differ by design (grdf: rear-axle reference, no slip angle;
  highway-env: centre reference with slip angle).

Reference points: highway-env's position is the body centre, grdf's the rear axle, which
for grdf's 5 m cars with a 1 m rear overhang lies ``length/2 - rear_overhang = 1.5 m``
behind the centre along the heading.  grdf judges lanes, neighbours and gaps at the body
centre, as highway-env does, so the same cars give the same decision inputs.

grdf's drivers go beyond highway-env's (braking limit, ACC model, blinker, gap acceptance,
wreck handling: :class:`grdf.sim.config.DriverModel`); these tests switch the extensions
off with ``DriverModel.highway_env()`` and compare the formulas that remain highway-env's.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("highway_env")

from highway_env.road.road import Road as HERoad  # noqa: E402
from highway_env.road.road import RoadNetwork  # noqa: E402
from highway_env.vehicle.behavior import IDMVehicle  # noqa: E402
from highway_env.vehicle.controller import ControlledVehicle  # noqa: E402

from grdf.sim.config import (  # noqa: E402
    NORMAL,
    DriverModel,
    LaneTraffic,
    PlatoonConfig,
    RoadConfig,
    SimConfig,
    TrafficConfig,
)
from grdf.sim.drivers import (  # noqa: E402
    abort_conflicting_changes,
    centres_of,
    mobil_decisions,
    pair_acceleration,
    vehicle_lanes,
)
from grdf.sim.idm import NOT_ZERO_EPS, IDMParams, idm_acceleration  # noqa: E402
from grdf.sim.road import Road  # noqa: E402
from grdf.sim.scene import Scene, SceneVehicle  # noqa: E402
from grdf.sim.simulator import Simulator  # noqa: E402
from grdf.sim.state import CAV, HDV, VehicleArrays  # noqa: E402

LANE_WIDTH = 4.0  # [m] highway-env StraightLane.DEFAULT_WIDTH, grdf RoadConfig default
CENTRE_TO_REAR_AXLE = 1.5  # [m] length/2 - rear_overhang of grdf's 5 m HDVs
FREQ = 15.0  # [Hz]
HIGHWAY_ENV = DriverModel.highway_env()

# highway-env IDMVehicle "normal" constants.
A_MAX, A_MIN, S0, T_HEADWAY = 3.0, -5.0, 5.0, 1.5
POLITENESS, MIN_GAIN, MAX_BRAKING = 0.0, 0.2, 2.0


def he_road() -> HERoad:
    """highway-env straight 3-lane road; the speed limit is high enough never to clip."""
    return HERoad(network=RoadNetwork.straight_road_network(3, speed_limit=100.0))


def he_vehicle(road: HERoad, x: float, y: float, heading: float, speed: float,
               target_speed: float, delta: float) -> IDMVehicle:
    """An IDMVehicle at the given centre position, registered on ``road``."""
    v = IDMVehicle(road, [x, y], heading=heading, speed=speed, target_speed=target_speed)
    v.DELTA = delta
    road.vehicles.append(v)
    return v


def fill_hdv_slots(v: VehicleArrays, slots: np.ndarray, hvs: list[IDMVehicle]) -> None:
    """Write highway-env vehicles into grdf slots as HDVs with highway-env's constants,
    the rear axle 1.5 m behind highway-env's centre along the heading (a unit test's
    direct state, for the functions below the simulator)."""
    cx = np.array([h.position[0] for h in hvs])
    cy = np.array([h.position[1] for h in hvs])
    hdg = np.array([h.heading for h in hvs])
    x, y = cx - CENTRE_TO_REAR_AXLE * np.cos(hdg), cy - CENTRE_TO_REAR_AXLE * np.sin(hdg)
    v.active[slots] = True
    v.kind[slots] = HDV
    v.vid[slots] = 1000 + np.arange(slots.size)
    v.x[slots], v.y[slots], v.heading[slots] = x, y, hdg
    v.speed[slots] = [h.speed for h in hvs]
    v.target_speed[slots] = [h.target_speed for h in hvs]
    v.accel[slots] = 0.0
    v.steering[slots] = 0.0
    v.length[slots], v.width[slots] = 5.0, 2.0
    v.wheelbase[slots], v.rear_overhang[slots] = 3.0, 1.0
    v.crashed[slots] = False
    v.ramp[slots] = False
    v.style[slots] = 1
    v.comfort_acc_max[slots], v.comfort_acc_min[slots] = A_MAX, A_MIN
    v.jam_distance[slots], v.time_headway[slots] = S0, T_HEADWAY
    v.delta[slots] = [h.DELTA for h in hvs]
    v.politeness[slots], v.min_acc_gain[slots] = POLITENESS, MIN_GAIN
    v.max_braking_imposed[slots] = MAX_BRAKING
    v.lane_change_delay[slots] = IDMVehicle.LANE_CHANGE_DELAY
    v.timer[slots] = [h.timer for h in hvs]
    v.brake_decel[slots] = 0.0
    v.brake_speed[slots] = 0.0


# ---------------------------------------------------------------------------- IDM
def test_idm_acceleration_matches_highway_env() -> None:
    rng = np.random.default_rng(20240611)
    road = he_road()
    n = 400
    rows = []  # (speed, target, distance, dv, has_front, delta, a_highway_env)
    pairs = []  # (ego, front or None) for the pair_acceleration check
    for i in range(n):
        lane = int(rng.integers(3))
        xe = rng.uniform(20.0, 400.0)
        if i % 10 == 0:
            d = 0.0 if i % 30 == 0 else rng.uniform(-NOT_ZERO_EPS, NOT_ZERO_EPS)  # below eps
        else:
            d = rng.uniform(1.0, 150.0)
        he_e, he_f = rng.uniform(-0.1, 0.1, 2)
        ve, vf = rng.uniform(0.0, 40.0, 2)
        v0 = rng.uniform(10.0, 40.0)
        delta = rng.uniform(3.5, 4.5)
        ego = IDMVehicle(road, [xe, LANE_WIDTH * lane], heading=he_e, speed=ve, target_speed=v0)
        ego.DELTA = delta
        front = None
        if i % 10 != 5:  # every tenth draw has no front vehicle
            front = IDMVehicle(road, [xe + d, LANE_WIDTH * lane + rng.uniform(-0.5, 0.5)],
                               heading=he_f, speed=vf, target_speed=vf)
        a_he = ego.acceleration(ego_vehicle=ego, front_vehicle=front)
        if front is None:
            rows.append((ve, v0, 1.0, 0.0, False, delta, a_he))
        else:
            rows.append((ve, v0, ego.lane_distance_to(front),
                         ve - vf * np.cos(he_f - he_e), True, delta, a_he))
        pairs.append((ego, front))
    speed, target, dist, dv, has_front, deltas, a_he = (np.array(c) for c in zip(*rows))
    has_front = has_front.astype(bool)
    assert has_front.sum() >= 0.85 * n and (np.abs(dist[has_front]) <= NOT_ZERO_EPS).sum() >= 30
    p = IDMParams(np.full(n, A_MAX), np.full(n, A_MIN), np.full(n, S0), np.full(n, T_HEADWAY),
                  deltas)  # gap_offset: highway-env's 5 m
    # grdf takes the bumper gap: centre distance minus half of each 5 m length
    a_grdf = idm_acceleration(speed, target, dist - 5.0, dv, has_front, p)
    np.testing.assert_allclose(a_grdf, a_he, rtol=1e-12, atol=1e-9)

    # The same through pair_acceleration on VehicleArrays (ego slot 2k, front slot 2k+1).
    va = VehicleArrays.empty(2 * n)
    slots = np.arange(2 * n)
    hvs = [h for e, f in pairs for h in (e, f if f is not None else e)]
    fill_hdv_slots(va, slots, hvs)
    ego_idx = slots[0::2]
    front_idx = np.where(has_front, slots[1::2], -1)
    a_pair = pair_acceleration(va, centres_of(va), ego_idx, front_idx, va.idm(ego_idx))
    np.testing.assert_allclose(a_pair, a_he, rtol=1e-12, atol=1e-9)


# -------------------------------------------------------------------------- MOBIL
def _mobil_states(seed: int, n_states: int, lateral: float, heading: float
                  ) -> tuple[int, list[tuple]]:
    """Compare MOBIL decisions on random states; returns (#decisions, disagreements)."""
    rng = np.random.default_rng(seed)
    groad = Road(RoadConfig(lanes_count=3))
    total, bad, changes = 0, [], {-1: 0, 0: 0, 1: 0}
    for s in range(n_states):
        n = int(rng.integers(5, 13))
        lane = rng.integers(0, 3, n)
        x = rng.uniform(10.0, 210.0, n)
        y = LANE_WIDTH * lane + rng.uniform(-lateral, lateral, n)
        hdg = rng.uniform(-heading, heading, n)
        speed = rng.uniform(15.0, 35.0, n)
        v0 = rng.uniform(15.0, 35.0, n)
        delta = rng.uniform(3.5, 4.5, n)
        road = he_road()
        hvs = [he_vehicle(road, x[i], y[i], hdg[i], speed[i], v0[i], delta[i]) for i in range(n)]
        he_targets = []
        for h in hvs:
            h.target_lane_index = h.lane_index
            h.timer = 2.0 * IDMVehicle.LANE_CHANGE_DELAY
            h.change_lane_policy()
            he_targets.append(h.target_lane_index[2])
        he_lane = np.array([h.lane_index[2] for h in hvs])
        va = VehicleArrays.empty(n)
        fill_hdv_slots(va, np.arange(n), hvs)
        va.lane[:] = vehicle_lanes(va, groad)
        va.target_lane[:] = va.lane
        dec_grdf = mobil_decisions(va, groad, np.arange(n), HIGHWAY_ENV)
        dec_he = np.array(he_targets)
        total += n
        for i in range(n):
            changes[int(np.sign(dec_he[i] - he_lane[i]))] += 1
            if dec_he[i] != dec_grdf[i] or he_lane[i] != va.lane[i]:
                bad.append((s, i, int(he_lane[i]), int(dec_he[i]), int(va.lane[i]),
                            int(dec_grdf[i]), x[i], y[i], hdg[i]))
    assert changes[-1] > 0.05 * total and changes[1] > 0.05 * total, changes
    return total, bad


def test_mobil_decisions_match_highway_env() -> None:
    # Near lane centres (|y - centre| < 0.5 m), |heading| < 0.05 rad; 300 states, 2601
    # decisions (267 left, 386 right, 1948 stay).  Measured: all agree.
    total, bad = _mobil_states(7, 300, lateral=0.5, heading=0.05)
    assert total > 2000
    assert not bad, f"{len(bad)}/{total} disagreements (state, vehicle, he lane, he target, " \
                    f"grdf lane, grdf target, x, y, heading): {bad[:10]}"


@pytest.mark.parametrize("seed", [8, 10])
def test_mobil_decisions_match_mid_lane_change(seed: int) -> None:
    # Up to 2 m off the centre, |heading| < 0.1 rad: vehicles between lanes count in both
    # (on_lane margin=1), judged at the body centre in both simulators.  Measured: all
    # 1227 (seed 8) and 1656 (seed 10) decisions agree.  (Judged at grdf's rear axle, 1.5
    # m behind the centre along the heading, 16 of the 1656 differed.)
    total, bad = _mobil_states(seed, 150 if seed == 8 else 200, lateral=2.0, heading=0.1)
    assert total > 1000
    assert not bad, f"{len(bad)}/{total} disagreements: {bad[:10]}"


# -------------------------------------------------------------------- trajectories
Spec = tuple[float, int, float, float, float]  # centre x [m], lane, speed, target speed, delta


def test_abort_rule_matches_highway_env_with_a_cav_changing_lane() -> None:
    # An HDV changing from lane 0 to 1 and a controlled vehicle (a CAV) changing from
    # lane 2 to 1, 30 m behind to 70 m ahead of it: highway-env's IDMVehicle aborts when
    # the CAV is ahead closer than its desired gap; grdf must decide the same.
    rng = np.random.default_rng(3)
    groad = Road(RoadConfig(lanes_count=3))
    n_abort, n = 0, 400
    for _ in range(n):
        road = he_road()
        x_h, dx = rng.uniform(50.0, 100.0), rng.uniform(-30.0, 70.0)
        h = he_vehicle(road, x_h, 0.3, 0.02, rng.uniform(15, 30), 30.0, 4.0)
        c = ControlledVehicle(road, [x_h + dx, 2 * LANE_WIDTH - 0.3], heading=-0.02,
                              speed=rng.uniform(15, 30))
        c.DELTA, c.timer = 4.0, 0.0  # read by fill_hdv_slots only
        road.vehicles.append(c)
        h.target_lane_index = ("0", "1", 1)
        c.target_lane_index = ("0", "1", 1)
        h.change_lane_policy()
        he_abort = h.target_lane_index[2] == 0
        va = VehicleArrays.empty(2)
        fill_hdv_slots(va, np.arange(2), [h, c])
        va.kind[1] = CAV
        va.lane[:] = vehicle_lanes(va, groad)
        va.target_lane[:] = 1
        grdf_abort = abort_conflicting_changes(va, centres_of(va), np.array([0]), None,
                                               np.array([0, 1]))[0]
        assert grdf_abort == he_abort, (dx, h.speed, c.speed)
        n_abort += he_abort
    assert 0.2 * n < n_abort < 0.8 * n  # both outcomes are exercised


def _grdf_sim_with(road: HERoad, duration: float) -> tuple[Simulator, np.ndarray]:
    """grdf Simulator started from a scene of exactly highway-env's vehicles (no platoon
    on the road, no traffic of its own, highway-env's driver model)."""
    cfg = SimConfig(
        traffic=TrafficConfig(lanes=(LaneTraffic(density=0.0),) * 3, window_behind=100.0,
                              window_ahead=2000.0, capacity=8, styles=(NORMAL,) * 3),
        # the (absent) platoon anchors the traffic window [-100, 2000] m at x = 0
        platoon=PlatoonConfig(size=1, lane=0, start_x=0.0, speed=0.0),
        drivers=HIGHWAY_ENV, frequency=FREQ, duration=duration,
    )
    scene = Scene(tuple(
        SceneVehicle(x=float(h.position[0] - CENTRE_TO_REAR_AXLE), y=float(h.position[1]),
                     speed=float(h.speed), target_speed=float(h.target_speed),
                     delta=float(h.DELTA), timer=float(h.timer))
        for h in road.vehicles), platoon=False)
    sim = Simulator(cfg)
    sim.reset(0, scene=scene)
    return sim, np.flatnonzero(sim.v.active)


def _run_both(specs: list[Spec], duration: float) -> tuple[np.ndarray, np.ndarray]:
    """(steps+1, n, 5) arrays [centre x, centre y, heading, speed, lane] of both runs."""
    road = he_road()
    for x, lane, speed, v0, delta in specs:
        he_vehicle(road, x, LANE_WIDTH * lane, 0.0, speed, v0, delta)
    sim, slots = _grdf_sim_with(road, duration)
    v, dt, zero = sim.v, sim.dt, np.zeros(1)
    he_hist, g_hist = [], []

    def record() -> None:
        he_hist.append([(h.position[0], h.position[1], h.heading, h.speed, h.lane_index[2])
                        for h in road.vehicles])
        h = v.heading[slots]
        g_hist.append(np.stack([v.x[slots] + CENTRE_TO_REAR_AXLE * np.cos(h),
                                v.y[slots] + CENTRE_TO_REAR_AXLE * np.sin(h), h,
                                v.speed[slots], v.lane[slots]], axis=1))

    record()
    for _ in range(sim.config.steps):
        road.act()
        road.step(dt)
        sim.step(zero, zero)
        record()
    assert v.active[slots].all() and not v.crashed[slots].any()
    assert not any(h.crashed for h in road.vehicles)
    return np.array(he_hist), np.array(g_hist)


def _lane_switch_steps(lanes: np.ndarray) -> list[list[int]]:
    return [np.flatnonzero(np.diff(lanes[:, i]) != 0).tolist() for i in range(lanes.shape[1])]


def test_trajectories_without_lane_change_agree() -> None:
    # One car per lane, plus a slower car far (280 m) behind the lane-1 car: IDM
    # accelerations, free-road and (weak) following, no MOBIL incentive anywhere.
    # Measured: max |dx| 2.3e-13 m, |dy| = 0, |dv| = 0.
    specs = [(420.0, 0, 25.0, 25.0, 4.0), (400.0, 1, 22.0, 28.0, 3.7),
             (470.0, 2, 30.0, 30.0, 4.3), (120.0, 1, 20.0, 24.0, 4.1)]
    he, g = _run_both(specs, duration=25.0)
    assert (he[..., 4] == he[0, :, 4]).all() and (g[..., 4] == g[0, :, 4]).all()
    np.testing.assert_allclose(g[..., 0], he[..., 0], rtol=0, atol=1e-6)
    np.testing.assert_allclose(g[..., 1], he[..., 1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(g[..., 3], he[..., 3], rtol=0, atol=1e-9)
    assert he[-1, 1, 3] > 27.0  # the lane-1 car really accelerated towards 28 m/s


# A slower leader ahead makes the follower overtake.  Measured deviations (centre, 25 s):
#   overtake_slow_leader: follower 28 -> 30 m/s behind a 15 m/s leader; changes right,
#       passes and returns:            max |dx| 0.15 m, |dy| 0.27 m, |dv| 0.04 m/s
#   overtake_gentle: 24 -> 27 m/s behind a 22 m/s leader:  |dx| 0.05 m, |dy| 0.26 m
#   overtake_left: from lane 2 into lane 1 ahead of a car there:
#                                      |dx| 0.07 m, |dy| 0.25 m, |dv| 0.01 m/s
# Lateral paths differ from the first steering step (the two bicycle models: rear-axle
# reference without slip angle against highway-env's centre with slip angle).  Lanes are
# judged at the body centre in both, so the cars cross the lane line in the same step,
# except the return of overtake_slow_leader one step later (the 0.27 m lateral
# difference); until then |dx| < 0.08 m.  (Judged at grdf's rear axle, every crossing came
# one step late and |dx| reached 1.18 m.)
#
# Where the tolerances come from:
# - y (a geometric estimate from the models, computed on each run): both cascades steer a
#   point onto the lane centre, grdf its rear axle, highway-env its body centre; grdf's
#   centre lies CENTRE_TO_REAR_AXLE ahead of its steered point along the heading, so the
#   centres differ sideways by up to CENTRE_TO_REAR_AXLE * sin(max |heading|) (0.31-0.33 m
#   on these runs), less as highway-env's slip angle carries its centre sideways faster
#   (measured 0.25-0.27 m).
# - heading (a bound from the cascade, computed on each run): both headings follow the same
#   first-order loop (KP_HEADING) to arcsin(-KP_LATERAL e / v), e the steered point's offset
#   from the target lane centre, so they differ by at most the references' difference:
#   KP_LATERAL * max|e_grdf - e_he| / min(v) times arcsin's slope at the largest argument
#   (0.036-0.058 rad here, measured 0.024-0.028 rad).
# - x, v (REGRESSION TOLERANCES, measured on these runs, re-run 2026-12-20): no closed-form
#   bound; they come from IDM reacting to gaps that differ by the lateral geometry above and, in
#   overtake_slow_leader, to a lane line crossed one step apart.  The loose model bound, a
#   one-step difference of highway-env's whole acceleration range (+-6 m/s^2), is
#   0.8 m/s; the tolerances are kept at about 1.5x the largest measured values instead so
#   that a change of the longitudinal model shows.
LANE_CHANGE_CASES = {
    "overtake_slow_leader": [(250.0, 1, 15.0, 15.0, 4.0), (180.0, 1, 28.0, 30.0, 3.8),
                             (100.0, 0, 25.0, 25.0, 4.2), (400.0, 2, 26.0, 26.0, 3.6)],
    "overtake_gentle": [(250.0, 1, 22.0, 22.0, 4.0), (150.0, 1, 24.0, 27.0, 3.8),
                        (60.0, 0, 25.0, 25.0, 4.2), (400.0, 2, 26.0, 26.0, 3.6)],
    "overtake_left": [(250.0, 2, 18.0, 18.0, 4.0), (170.0, 2, 27.0, 29.0, 4.4),
                      (100.0, 1, 26.0, 26.0, 3.9)],
}
X_TOL, V_TOL = 0.25, 0.06  # [m], [m/s] regression tolerances (see above)
X_TOL_BEFORE_SWITCH = 0.1  # [m] regression tolerance: measured < 0.08 m


def _lateral_bounds(he: np.ndarray, g: np.ndarray) -> tuple[float, float]:
    """(|dy|, |d heading|) bounds of the two bicycle models on these runs (see above)."""
    psi = max(np.abs(he[..., 2]).max(), np.abs(g[..., 2]).max())
    y_bound = CENTRE_TO_REAR_AXLE * np.sin(psi)
    # lateral offsets of the steered points: grdf's rear axle, highway-env's centre
    e = (g[..., 1] - CENTRE_TO_REAR_AXLE * np.sin(g[..., 2])) - he[..., 1]
    v_min = min(he[..., 3].min(), g[..., 3].min())
    arg = min(ControlledVehicle.KP_LATERAL * LANE_WIDTH / v_min, 0.99)  # largest arcsin input
    heading_bound = ControlledVehicle.KP_LATERAL * np.abs(e).max() / v_min / np.sqrt(1 - arg**2)
    return float(y_bound), float(heading_bound)


@pytest.mark.parametrize("case", sorted(LANE_CHANGE_CASES))
def test_trajectories_with_lane_change_agree(case: str) -> None:
    he, g = _run_both(LANE_CHANGE_CASES[case], duration=25.0)
    he_sw, g_sw = _lane_switch_steps(he[..., 4]), _lane_switch_steps(g[..., 4])
    assert he_sw[1], "the follower should change lane"
    # Same lane changes, in the same step (the first of each car) or one step apart.
    assert [len(s) for s in he_sw] == [len(s) for s in g_sw], (he_sw, g_sw)
    for a, b in zip(he_sw, g_sw):
        assert a[:1] == b[:1] and all(abs(sb - sa) <= 1 for sa, sb in zip(a, b)), (he_sw, g_sw)
    assert (he[-1, :, 4] == g[-1, :, 4]).all()
    d = np.abs(g - he)
    assert d[..., 0].max() < X_TOL
    y_bound, heading_bound = _lateral_bounds(he, g)
    assert d[..., 1].max() < y_bound, (d[..., 1].max(), y_bound)
    assert d[..., 2].max() < heading_bound, (d[..., 2].max(), heading_bound)
    assert d[..., 3].max() < V_TOL
    differ = np.flatnonzero((he[..., 4] != g[..., 4]).any(axis=1))
    first = int(differ[0]) if differ.size else len(d) - 1
    assert d[: first + 1, :, 0].max() < X_TOL_BEFORE_SWITCH
