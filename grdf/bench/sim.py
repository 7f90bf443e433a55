"""Speed of grdf's vectorised simulator against highway-env on the same traffic.

Part 1: a 3-lane road with N HDVs (IDM/MOBIL with highway-env's "normal" constants,
15 Hz, no rendering) from the same seeded placements in

- highway-env, stepped by hand: ``road.act(); road.step(dt)`` over ``IDMVehicle``s;
- highway-env's ``gymnasium.make("highway-v0")`` (its own placements: one ego + N-1
  IDM vehicles, ``policy_frequency`` 1 so 15 simulation steps per ``env.step``);
- grdf's ``Simulator.step`` holding exactly those HDVs (its platoon slot deactivated);
- grdf's ``SimulatorBatch`` holding ``--batch`` copies of those HDVs, one road per
  episode, all stepped in one set of arrays (each copy evolves exactly as the lone
  road; the vehicle-steps of all copies count);
- grdf's ``Simulator`` with its own background traffic (density calibrated to about N
  vehicles) and a 3-CAV platoon driven by the ``ReferenceController``.

It prints vehicle-steps per second of each and grdf's speed-up, for one road and for
the batch.

Part 2: grdf's step time with its own traffic at about 30, 120 and 500 vehicles (a
long window and a large capacity; the actual active counts are printed) and the
ratio of per-vehicle step time at the largest vs the smallest count.

``--profile`` adds a cProfile listing and a per-phase breakdown of grdf's step.

    python benchmarks/sim_vs_highway_env.py [--steps 300] [--counts 30 60]
                                            [--scaling 30 120 500] [--batch 16]
                                            [--no-gym] [--profile]
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import importlib.util
import io
import pstats
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from grdf.bench import standalone
from grdf.cliargs import Distinct, integer, seed
from grdf.sim.batch import SimulatorBatch
from grdf.sim.config import (
    NORMAL,
    DriverModel,
    LaneTraffic,
    PlatoonConfig,
    SimConfig,
    TrafficConfig,
)
from grdf.sim.reference import ReferenceController
from grdf.sim.scene import Scene, SceneVehicle
from grdf.sim.simulator import Simulator

FREQ = 15.0  # [Hz] highway-env's default simulation frequency
LANES = 3
LANE_WIDTH = 4.0  # [m]
CENTRE_TO_REAR_AXLE = 1.5  # [m] grdf HDVs: length/2 - rear_overhang


@dataclass
class Placement:
    """Initial HDVs: centre x [m], lane, speed [m/s], desired speed [m/s], IDM delta."""

    x: np.ndarray
    lane: np.ndarray
    speed: np.ndarray
    target_speed: np.ndarray
    delta: np.ndarray

    @property
    def n(self) -> int:
        """Number of placed HDVs."""
        return int(self.x.size)


def seeded_placement(n: int, seed: int) -> Placement:
    """``n`` HDVs spread over the 3 lanes, 20-40 m apart within a lane, seeded."""
    rng = np.random.default_rng(seed)
    lane = np.arange(n) % LANES
    x = np.empty(n)
    for k in range(LANES):
        sel = np.flatnonzero(lane == k)
        x[sel] = 50.0 + 10.0 * k + np.cumsum(rng.uniform(20.0, 40.0, sel.size))
    return Placement(x, lane, rng.uniform(20.0, 28.0, n), rng.uniform(22.0, 32.0, n),
                     rng.uniform(3.5, 4.5, n))


# ------------------------------------------------------------------- highway-env
def highway_env_road(pl: Placement) -> Any:
    """highway-env Road with one IDMVehicle per placed HDV."""
    from highway_env.road.road import Road, RoadNetwork
    from highway_env.vehicle.behavior import IDMVehicle

    road = Road(network=RoadNetwork.straight_road_network(LANES, speed_limit=100.0),
                np_random=np.random.RandomState(0))
    for i in range(pl.n):
        v = IDMVehicle(road, [pl.x[i], LANE_WIDTH * pl.lane[i]], heading=0.0,
                       speed=float(pl.speed[i]), target_speed=float(pl.target_speed[i]))
        v.DELTA = float(pl.delta[i])
        road.vehicles.append(v)
    return road


def time_highway_env_manual(pl: Placement, steps: int) -> tuple[float, object]:
    """Wall time of ``steps`` manual highway-env steps of the placement, and the road."""
    road = highway_env_road(pl)
    dt = 1.0 / FREQ
    t0 = time.perf_counter()
    for _ in range(steps):
        road.act()
        road.step(dt)
    return time.perf_counter() - t0, road


def time_highway_v0(n: int, steps: int, seed: int) -> tuple[float, int, int]:
    """Seconds for ``steps`` simulation steps of highway-v0 with n vehicles in total."""
    import gymnasium
    import highway_env  # noqa: F401  (registers the environments)

    config = {
        "lanes_count": LANES, "vehicles_count": n - 1, "simulation_frequency": int(FREQ),
        "policy_frequency": 1, "duration": 10_000, "offroad_terminal": False,
    }
    env = gymnasium.make("highway-v0", config=config, render_mode=None)
    env.reset(seed=seed)
    frames = int(FREQ)  # simulation steps per env.step
    env_steps = max(1, steps // frames)
    uw: Any = env.unwrapped
    idle = uw.action_type.actions_indexes["IDLE"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # stepping on after a crash of the ego is fine here
        t0 = time.perf_counter()
        for _ in range(env_steps):
            env.step(idle)
        elapsed = time.perf_counter() - t0
    count = len(uw.road.vehicles)
    env.close()
    return elapsed, count, env_steps * frames


# -------------------------------------------------------------------------- grdf
def same_hdv_config(pl: Placement, steps: int) -> SimConfig:
    """A config with no traffic of its own and room for the placed HDVs, driving by
    highway-env's model (``DriverModel.highway_env()``: both simulators run the same drivers)."""
    return SimConfig(
        traffic=TrafficConfig(lanes=(LaneTraffic(density=0.0),) * LANES, window_behind=100.0,
                              window_ahead=2000.0, capacity=pl.n + 8,
                              styles=(NORMAL, NORMAL, NORMAL)),
        drivers=DriverModel.highway_env(),
        platoon=PlatoonConfig(size=1, lane=0, start_x=0.0, speed=0.0),
        frequency=FREQ, duration=steps / FREQ,
    )


def place_same_hdvs(sim: Simulator, pl: Placement) -> np.ndarray:
    """Reset ``sim`` with exactly the placed HDVs as its scene (highway-env's "normal"
    drivers, no platoon on the road); returns their slots."""
    scene = Scene(tuple(
        SceneVehicle(x=float(pl.x[i] - CENTRE_TO_REAR_AXLE), lane=int(pl.lane[i]),
                     speed=float(pl.speed[i]), target_speed=float(pl.target_speed[i]),
                     delta=float(pl.delta[i]),
                     # highway-env's start phase of the MOBIL timer
                     timer=float((pl.x[i] + LANE_WIDTH * pl.lane[i]) * np.pi % 1.0))
        for i in range(pl.n)), platoon=False)
    sim.reset(0, scene=scene)
    return np.flatnonzero(sim.v.active)


def grdf_sim_with(pl: Placement, steps: int) -> tuple[Simulator, np.ndarray]:
    """grdf Simulator holding exactly the placed HDVs (the platoon slot deactivated)."""
    sim = Simulator(same_hdv_config(pl, steps))
    return sim, place_same_hdvs(sim, pl)


def time_grdf_batch(pl: Placement, steps: int, size: int) -> tuple[float, SimulatorBatch]:
    """Wall time of ``steps`` steps of a batch of ``size`` copies of the placed HDVs."""
    batch = SimulatorBatch(same_hdv_config(pl, steps), size)
    for ep in batch.episodes:
        place_same_hdvs(ep, pl)
    zero = np.zeros((size, 1))
    t0 = time.perf_counter()
    for _ in range(steps):
        batch.step(zero, zero)
    return time.perf_counter() - t0, batch


def time_grdf_same(pl: Placement, steps: int) -> tuple[float, Simulator, np.ndarray]:
    """Wall time of ``steps`` grdf steps holding exactly the placed HDVs."""
    sim, slots = grdf_sim_with(pl, steps)
    zero = np.zeros(1)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(zero, zero)
    return time.perf_counter() - t0, sim, slots


def own_traffic_config(density: float, span: float, steps: int) -> SimConfig:
    """Simulator config with its own traffic at ``density`` [veh/km/lane] over ``span`` [m]."""
    behind = min(2000.0, max(30.0, 0.4 * span))
    ahead = min(2000.0, max(50.0, span - behind))
    n_max = int(LANES * density * (behind + ahead) / 1000.0)
    return SimConfig(
        traffic=TrafficConfig(lanes=(LaneTraffic(density=density),) * LANES,
                              window_behind=behind, window_ahead=ahead,
                              capacity=int(min(20000, 2 * n_max + 64))),
        platoon=PlatoonConfig(start_x=behind + 100.0),
        frequency=FREQ, duration=steps / FREQ,
    )


def calibrated_config(target: int, steps: int, seed: int) -> SimConfig:
    """Own-traffic config whose initial active count is close to ``target``.

    Density 40 veh/km/lane (dense but flowing); the window length is chosen for the
    target count (up to the 4 km maximum, then the density is raised) and refined from
    the counts actually placed at reset.
    """
    density, span = 40.0, target / (LANES * 40.0) * 1000.0
    if span > 4000.0:
        density, span = min(80.0, target / (LANES * 4.0)), 4000.0
    for _ in range(4):
        cfg = own_traffic_config(density, span, steps)
        sim = Simulator(cfg)
        sim.reset(seed)
        got = int(sim.v.active.sum())
        if abs(got - target) <= max(1, 0.02 * target):
            break
        scale = target / max(got, 1)
        if span * scale <= 4000.0:
            span = max(80.0, span * scale)
        else:
            span, density = 4000.0, min(80.0, density * scale * span / 4000.0)
    return cfg


def time_grdf_reference(cfg: SimConfig, steps: int, seed: int) -> tuple[float, np.ndarray]:
    """Seconds for ``steps`` of Simulator + ReferenceController; active count per step."""
    sim = Simulator(cfg)
    ctl = ReferenceController()
    inp = sim.reset(seed)
    ctl.reset(inp, np.random.default_rng(seed))
    counts = np.empty(steps, dtype=np.int64)
    t0 = time.perf_counter()
    for k in range(steps):
        acc, steer = ctl.act(inp)
        sim.step(acc, steer)
        inp = sim.control_input()
        counts[k] = int(sim.v.active.sum())
    return time.perf_counter() - t0, counts


def best_of(repeats: int, fn: Callable[[], Any]) -> Any:
    """Run ``fn`` ``repeats`` times; the result with the smallest elapsed time (first)."""
    runs = [fn() for _ in range(max(1, repeats))]
    return min(runs, key=lambda r: r[0])


# ----------------------------------------------------------------------- profile
def profile_grdf(pl: Placement, steps: int) -> None:
    """cProfile listing and a per-phase breakdown of grdf's Simulator.step."""
    import grdf.sim.step as stepmod

    sim, _ = grdf_sim_with(pl, steps)
    zero = np.zeros(1)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(steps):
        sim.step(zero, zero)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(18)
    print(out.getvalue())

    # Per-phase wall time (no profiler overhead): wrap the phases for this run only.
    acc: dict[str, float] = collections.defaultdict(float)
    saved: list[tuple[object, str, object]] = []

    def wrap(owner: object, name: str) -> None:
        f = getattr(owner, name)
        saved.append((owner, name, f))

        def timed(*a, **k):
            t = time.perf_counter()
            r = f(*a, **k)
            acc[name] += time.perf_counter() - t
            return r

        setattr(owner, name, timed)

    for name in ("occupancy", "abort_conflicting_changes", "driver_table",
                 "mobil_from_table", "idm_commands", "steering_cascade", "integrate",
                 "_collisions", "apply_cav_commands"):
        wrap(stepmod, name)
    for name in ("trigger_hard_brake", "cut_in_events", "top_up_traffic"):
        wrap(Simulator, name)
    try:
        sim, _ = grdf_sim_with(pl, steps)
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.step(zero, zero)
        total = time.perf_counter() - t0
    finally:
        for owner, name, f in reversed(saved):
            setattr(owner, name, f)
    print(f"grdf Simulator.step phases, {pl.n} HDVs, {steps} steps "
          f"(total {1e6 * total / steps:.0f} us/step):")
    for name, t in sorted(acc.items(), key=lambda kv: -kv[1]):
        print(f"  {name:28s} {1e6 * t / steps:8.1f} us/step  {100 * t / total:5.1f} %")
    rest = total - sum(acc.values())
    print(f"  {'(rest of step)':28s} {1e6 * rest / steps:8.1f} us/step  {100 * rest / total:5.1f} %")


# -------------------------------------------------------------------------- main
DESCRIPTION = __doc__
MAX_SCALING = 850  # [-] the calibrated own-traffic window holds at most about this many


def requirement() -> str | None:
    """None when highway-env, the peer of this benchmark, is installed; else what to do."""
    if importlib.util.find_spec("highway_env") is None:
        return ("grdf bench sim measures grdf against highway-env, which is not installed: "
                "pip install -e '.[dev]' (grdf bench planner and pdi need nothing more)")
    return None


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    ap.add_argument("--steps", type=integer(1, 100_000), default=300,
                    help="[-] simulation steps per run (15 Hz), 1..100000")
    ap.add_argument("--seed", type=seed, default=0, help="[-] placement and traffic seed")
    ap.add_argument("--counts", type=integer(1, 500), nargs="+", action=Distinct,
                    default=[30, 60], help="[-] vehicle counts of the comparison with "
                    "highway-env, each in 1..500")
    ap.add_argument("--scaling", type=integer(1, MAX_SCALING), nargs="+", action=Distinct,
                    default=[30, 120, 500],
                    help=f"[-] vehicle counts of grdf's scaling run, each in 1..{MAX_SCALING}")
    ap.add_argument("--batch", type=integer(1, 256), default=16,
                    help="[-] episodes of a SimulatorBatch run, 1..256 (1: no batch run)")
    ap.add_argument("--repeats", type=integer(1, 20), default=3,
                    help="[-] grdf runs per case, the best kept, 1..20")
    ap.add_argument("--he-repeats", type=integer(1, 20), default=1,
                    help="[-] highway-env runs per case, the best kept, 1..20")
    ap.add_argument("--no-gym", action="store_true", help="skip the highway-v0 reference")
    ap.add_argument("--profile", action="store_true", help="profile grdf's step")


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark from its own command line."""
    standalone(__name__, argv)


def compare_with_highway_env(args: argparse.Namespace) -> list[tuple]:
    """Step 1: the same HDVs in highway-env and grdf (lone, batched, own traffic); prints a
    row per simulator and returns (n, highway-env, one road, batch) vehicle-steps/s."""
    steps = args.steps
    summary: list[tuple] = []
    for n in args.counts:
        pl = seeded_placement(n, args.seed + n)
        t_he, road = best_of(args.he_repeats, partial(time_highway_env_manual, pl, steps))
        t_g, sim, slots = best_of(args.repeats, partial(time_grdf_same, pl, steps))
        cfg = calibrated_config(n, steps, args.seed)
        t_r, counts = best_of(args.repeats, partial(time_grdf_reference, cfg, steps, args.seed))
        rows = [("highway-env Road + IDMVehicle (manual)", n, t_he, steps)]
        if not args.no_gym:
            t_gym, n_gym, steps_gym = best_of(
                args.he_repeats, partial(time_highway_v0, n, steps, args.seed))
            rows.append(("highway-env highway-v0 (gymnasium)", n_gym, t_gym, steps_gym))
        rows.append(("grdf Simulator, same HDVs", n, t_g, steps))
        t_b = None
        if args.batch > 1:
            t_b, batch = best_of(args.repeats, partial(time_grdf_batch, pl, steps, args.batch))
            rows.append((f"grdf SimulatorBatch, {args.batch} x same HDVs", n * args.batch, t_b,
                         steps))
        rows.append(("grdf Simulator + ReferenceController (own)", float(counts.mean()), t_r,
                     steps))
        vps_he = n * steps / t_he
        for name, nv, t, st in rows:
            vps = nv * st / t
            speed_up = f"{vps / vps_he:13.1f}x" if name.startswith("grdf") else ""
            print(f"{nv:8.0f}  {name:44s} {1e6 * t / st:9.0f} {vps:12.0f} {speed_up:>14}")
        # The two simulators ran the same traffic: how close did they end up?
        he_x = np.array([h.position[0] for h in road.vehicles])
        g_x = sim.v.x[slots] + CENTRE_TO_REAR_AXLE * np.cos(sim.v.heading[slots])
        n_lc = sum(e.kind == "lane_change" for e in sim.events)
        print(f"{'':8}  (same-HDV runs: median |x_grdf - x_highway-env| after {steps / FREQ:g} s "
              f"{np.median(np.abs(g_x - he_x)):.2f} m, max {np.max(np.abs(g_x - he_x)):.1f} m; "
              f"grdf lane changes {n_lc}; own-traffic active {counts.min()}-{counts.max()})")
        summary.append((n, vps_he, n * steps / t_g,
                        None if t_b is None else n * args.batch * steps / t_b))
    return summary


def print_verdicts(summary: list[tuple], batch: int) -> None:
    """Step 2: grdf / highway-env against the 50x (100x from 60 vehicles) targets."""
    print()
    for n, vps_he, vps_g, vps_b in summary:
        target = 100.0 if n >= 60 else 50.0
        for label, vps in (("one road", vps_g), (f"{batch} roads in one batch", vps_b)):
            if vps is None:
                continue
            ratio = vps / vps_he
            verdict = "met" if ratio >= target else "NOT met"
            print(f"{n} vehicles per road, {label}: grdf / highway-env = {ratio:.1f}x "
                  f"vehicle-steps per second (target >= {target:g}x: {verdict})")



def scaling_benchmark(args: argparse.Namespace) -> None:
    """Step 3: grdf's step time against the number of vehicles, and its least-squares line."""
    steps = args.steps
    print(f"\ngrdf scaling (Simulator + ReferenceController, own traffic, {steps} steps)")
    head = (f"{'target':>6} {'active (min-mean-max)':>22} {'density':>8} {'window':>7} "
            f"{'us/step':>9} {'us/veh-step':>12} {'veh-steps/s':>12}")
    print(head)
    print("-" * len(head))
    per_vehicle = []
    for n in args.scaling:
        cfg = calibrated_config(n, steps, args.seed)
        t, counts = best_of(args.repeats, partial(time_grdf_reference, cfg, steps, args.seed))
        tr = cfg.traffic
        mean_n = float(counts.mean())
        per_vehicle.append((mean_n, t / steps))
        print(f"{n:6d} {f'{counts.min()}-{mean_n:.0f}-{counts.max()}':>22} "
              f"{tr.lanes[0].density:8.1f} {tr.window_behind + tr.window_ahead:6.0f}m "
              f"{1e6 * t / steps:9.0f} {1e6 * t / steps / mean_n:12.2f} "
              f"{mean_n * steps / t:12.0f}")
    # Ratios and the line need different vehicle counts (small targets all calibrate to the
    # platoon and the few cars of the shortest window).
    distinct = len({n for n, _ in per_vehicle})
    if distinct < len(per_vehicle):
        print("(some targets gave the same vehicle count: no ratio between those)")
    if len(per_vehicle) >= 2 and per_vehicle[0][0] != per_vehicle[-1][0]:
        (n0, t0), (n1, t1) = per_vehicle[0], per_vehicle[-1]
        print(f"per-vehicle step time {n1:.0f} vs {n0:.0f} vehicles: {(t1 / n1) / (t0 / n0):.2f} "
              f"(1 = linear growth; < 1: a fixed per-step cost dominates); step time ratio "
              f"{t1 / t0:.2f} for {n1 / n0:.1f}x the vehicles; marginal cost "
              f"{1e6 * (t1 - t0) / (n1 - n0):.2f} us per added vehicle")
    if len(per_vehicle) >= 3 and distinct >= 3:
        ns, ts = np.array(per_vehicle).T
        b, a = np.polyfit(ns, ts, 1)
        dev = np.max(np.abs(a + b * ns - ts) / ts)
        print(f"least-squares line: step time = {1e6 * a:.0f} us + {1e6 * b:.2f} us x vehicles; "
              f"largest deviation of a measured point from it {100 * dev:.1f} %")



def run(args: argparse.Namespace) -> None:
    """Run the comparison with highway-env, the verdicts, the scaling benchmark and (with
    ``--profile``) a profile of grdf's step; print tables."""
    steps = args.steps

    print(f"3-lane road, IDM/MOBIL HDVs, {FREQ:g} Hz, {steps} steps, no rendering; "
          f"best of {args.repeats} (grdf) / {args.he_repeats} (highway-env) runs\n")
    head = (f"{'vehicles':>8}  {'simulator':44s} {'us/step':>9} {'veh-steps/s':>12} "
            f"{'grdf speed-up':>14}")
    print(head)
    print("-" * len(head))
    print_verdicts(compare_with_highway_env(args), args.batch)
    scaling_benchmark(args)
    if args.profile:
        n = max(args.counts)
        print(f"\n--- profile of grdf's step, {n} HDVs, {max(steps, 1000)} steps ---")
        profile_grdf(seeded_placement(n, args.seed + n), max(steps, 1000))


if __name__ == "__main__":
    main()
