"""How credible the background traffic is, and what it does to the platoon.

For every scenario (``cut-in``, ``hard-brake``, ``free``) over seeds 0..N-1:

- **traffic** (the built-in ``reference`` controller, every episode run to its full
  duration, batched): HDV-HDV collisions per episode with their breakdown by manoeuvre
  (:mod:`grdf.sim.crashes`); until the platoon's first collision, HDV mean speed per lane
  within 100 m of the platoon's leader and over the whole traffic window (outside the
  merge zone), the rightmost lane's mean speed inside the merge zone, the HDVs' mean
  desired speed near the platoon and crashed cars within 100 m at any moment; the
  cut-in pressure (share of episodes with a cut-in into the platoon);
- **methods** (``keep-lane``, ``siplc``, ``suplc`` as ``grdf evaluate`` runs them, ending
  at the platoon's first collision): collision rate (Wilson 95 % interval), mean
  platoon speed, the platoon collisions by kind, and, for each collision, whether the
  lane on the platoon's far side had room for the member that crashed 2 s before
  (the baselines' one-car gap rule): a collision that moving would have avoided.

    grdf bench traffic [--seeds 100] [--workers 2] [--scenarios cut-in free]
                       [--methods keep-lane siplc suplc] [--batch 10]
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from grdf.baselines.registry import make_controller
from grdf.baselines.trigger import GapParams, gap_is_safe
from grdf.bench import standalone
from grdf.cliargs import Distinct, integer
from grdf.sim.config import SCENARIOS, SimConfig
from grdf.sim.crashes import Crash, explain_crashes, frame_vehicles
from grdf.sim.episode import EpisodeLog, run_episode
from grdf.sim.interface import ControlInput
from grdf.sim.measure import measure_traffic, pooled
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator

ROOM_BEFORE = 2.0  # [s] how long before a collision the escape lane is checked
METHODS = ("keep-lane", "siplc", "suplc")
Record = dict[str, Any]


# ------------------------------------------------------------------ per episode
def collision_kind(c: Crash) -> str:
    """The platoon collision kinds of the README table."""
    if c.rear.kind == c.front.kind == "CAV":
        return "CAV-CAV"
    if c.manoeuvre == "into wreck":
        return "into a wreck"
    if c.manoeuvre in ("two changers into one lane", "both changing"):
        return "both changing lane"
    if c.manoeuvre == "side impact, changer turning":
        turning = c.rear if c.striker == c.rear.vid else c.front
        return f"side impact, {turning.kind} turning"
    cut = " cutting in" if c.manoeuvre == "new follower into changer" else ""
    cut = " changing lane" if c.manoeuvre == "changer into new leader" else cut
    if c.manoeuvre == "changer into new leader":
        return f"{c.rear.kind}{cut} rear-ends {c.front.kind}"
    return f"{c.rear.kind} rear-ends {c.front.kind}{cut}"


def had_room(log: EpisodeLog, cfg: SimConfig, c: Crash) -> bool:
    """Whether, ROOM_BEFORE s before collision ``c``, the lane beside the crashing
    member away from the other party had room for it (the baselines' one-car gap)."""
    a = log.arrays
    k = max(int(round((c.time - ROOM_BEFORE) * cfg.frequency)), 0)
    cav = c.rear if c.rear.kind == "CAV" else c.front
    other = c.front if cav is c.rear else c.rear
    slots = np.flatnonzero((a["vid"][k] == cav.vid) & a["active"][k])
    if slots.size == 0:
        return False
    s = int(slots[0])
    lane = int(a["lane"][k, s])
    away = lane - 1 if other.lane >= lane else lane + 1
    if not 0 <= away < cfg.road.lanes_count:
        away = lane + 1 if away < 0 else lane - 1
    inp = _control_input(frame_vehicles(a, k, cfg), log.platoon, cfg)
    x, v = float(inp.x[s]), float(inp.speed[s])
    return gap_is_safe(inp, away, x, x, v, GapParams())


def _control_input(fr: Any, platoon: np.ndarray, cfg: SimConfig) -> ControlInput:
    return ControlInput(
        time=0.0, step=0, dt=cfg.dt, x=fr.x, y=fr.y, heading=fr.heading, speed=fr.speed,
        accel=fr.accel, steering=fr.steering, length=fr.length, width=fr.width, lane=fr.lane,
        target_lane=fr.target_lane, active=fr.active, crashed=fr.crashed, platoon=platoon,
        lanes_count=cfg.road.lanes_count, lane_width=cfg.road.lane_width,
        rear_overhang=cfg.platoon.rear_overhang, wheelbase=cfg.platoon.wheelbase, vid=fr.vid)


def method_record(log: EpisodeLog, cfg: SimConfig) -> Record:
    """Platoon outcome of one evaluated episode."""
    crashes = [c for c in explain_crashes(log, cfg) if c.parties != "HDV-HDV"]
    first = crashes[:1]
    return {
        "seed": log.seed, "collision": bool(crashes),
        "speed": float(log.arrays["speed"][:, log.platoon].mean()),
        "kinds": [collision_kind(c) for c in first],
        "room": [had_room(log, cfg, c) for c in first],
        "cut_ins": sum(e.kind == "cut_in" for e in log.events),
    }


# -------------------------------------------------------------------- running
def _traffic_chunk(args: tuple[str, list[int]]) -> list[Record]:
    scenario, seeds = args
    return measure_traffic(scenario_config(scenario), seeds, batch=len(seeds))


def _method_job(args: tuple[str, str, int]) -> Record:
    scenario, method, seed = args
    cfg = scenario_config(scenario)
    log = run_episode(Simulator(cfg), make_controller(method, cfg), seed)
    return method_record(log, cfg) | {"method": method}


def _map(fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int) -> list[Any]:
    """``fn`` over ``jobs`` in order, on ``workers`` processes."""
    if workers <= 1:
        return [fn(j) for j in jobs]
    with mp.get_context("spawn").Pool(workers) as pool:
        return pool.map(fn, jobs, chunksize=1)


def run_traffic(scenario: str, seeds: Sequence[int], workers: int, batch: int) -> list[Record]:
    """Traffic records of ``seeds`` (in order)."""
    chunks = [(scenario, list(seeds[i:i + batch])) for i in range(0, len(seeds), batch)]
    return [r for part in _map(_traffic_chunk, chunks, workers) for r in part]


def run_methods(scenario: str, methods: Sequence[str], seeds: Sequence[int],
                workers: int) -> list[Record]:
    """Method records of every (method, seed)."""
    return _map(_method_job, [(scenario, m, s) for m in methods for s in seeds], workers)


# ---------------------------------------------------------------- statistics
def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score 95 % interval of a proportion k / n."""
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    d = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return centre - half, centre + half


def mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and normal 95 % half-width over episodes."""
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return float(v.mean()) if v.size else float("nan"), float("nan")
    return float(v.mean()), float(1.96 * v.std(ddof=1) / math.sqrt(v.size))


# ------------------------------------------------------------------- tables
def traffic_rows(scenario: str, recs: Sequence[Record], lanes: int) -> list[tuple[str, str]]:
    """(figure, value) rows of the traffic table for one scenario."""
    n = len(recs)
    hh, hh_ci = mean_ci([len(r["hdv_crashes"]) for r in recs])
    kinds = Counter(m for r in recs for m in r["hdv_crashes"])
    rows = [("HDV-HDV collisions / episode", f"{hh:.3f} ± {hh_ci:.3f}"
             + (f" ({', '.join(f'{k} {v}' for k, v in kinds.most_common())})" if kinds else ""))]
    near = [f"{pooled(recs, f'near_{k}'):.1f}" for k in range(lanes)]
    window = [f"{pooled(recs, f'window_{k}'):.1f}" for k in range(lanes)]
    rows.append(("HDV speed per lane (0 = left) within 100 m of the platoon [m/s]",
                 " / ".join(near)))
    rows.append(("HDV speed per lane, whole window, outside the merge zone [m/s]",
                 " / ".join(window)))
    if not math.isnan(pooled(recs, "zone_right")):
        rows.append(("rightmost lane in the merge zone [m/s]", f"{pooled(recs, 'zone_right'):.1f}"))
    ratio = pooled(recs, "near_all") / pooled(recs, "desired_near")
    rows.append(("HDV speed near the platoon / their desired speed",
                 f"{pooled(recs, 'near_all'):.1f} / {pooled(recs, 'desired_near'):.1f} = {ratio:.2f}"))
    wr, wr_ci = mean_ci([r["wrecks_near"] for r in recs])
    rows.append(("crashed cars within 100 m at any moment", f"{wr:.3f} ± {wr_ci:.3f}"))
    k = sum(r["cut_ins"] > 0 for r in recs)
    lo, hi = wilson(k, n)
    rows.append(("cut-in pressure (episodes with a cut-in)",
                 f"{k / n:.2f} [{lo:.2f}, {hi:.2f}]; {sum(r['cut_ins'] for r in recs) / n:.1f}"
                 " cut-ins / episode"))
    kp = sum(r["platoon_collision"] for r in recs)
    lo, hi = wilson(kp, n)
    rows.append(("platoon collision rate, reference controller",
                 f"{kp / n:.2f} [{lo:.2f}, {hi:.2f}]"))
    return rows


def method_rows(recs: Sequence[Record], methods: Sequence[str]) -> list[list[str]]:
    """One row per method: collision rate, speed, kinds, room to move."""
    rows = []
    for m in methods:
        rs = [r for r in recs if r["method"] == m]
        n, k = len(rs), sum(r["collision"] for r in rs)
        lo, hi = wilson(k, n)
        sp, sp_ci = mean_ci([r["speed"] for r in rs])
        kinds = Counter(x for r in rs for x in r["kinds"])
        room = [x for r in rs for x in r["room"]]
        rows.append([m, f"{k / n:.2f} [{lo:.2f}, {hi:.2f}]", f"{sp:.1f} ± {sp_ci:.1f}",
                     ", ".join(f"{kk} {v}" for kk, v in kinds.most_common()) or "-",
                     f"{sum(room)} of {len(room)}" if room else "-"])
    return rows


DESCRIPTION = __doc__


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    ap.add_argument("--seeds", type=integer(1, 100_000), default=100,
                    help="[-] episodes per scenario and method: seeds 0..N-1, 1..100000")
    ap.add_argument("--workers", type=integer(1, 64), default=2, help="[-] processes, 1..64")
    ap.add_argument("--batch", type=integer(1, 256), default=10,
                    help="[-] traffic episodes per SimulatorBatch, 1..256")
    ap.add_argument("--scenarios", nargs="+", action=Distinct, default=list(SCENARIOS),
                    choices=SCENARIOS, help="scenarios to measure")
    ap.add_argument("--methods", nargs="*", action=Distinct, default=list(METHODS),
                    choices=METHODS, help="platoon methods (none: traffic only)")


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark from its own command line."""
    standalone(__name__, argv)


def run(args: argparse.Namespace) -> None:
    """Run and print the traffic and method tables."""
    seeds = list(range(args.seeds))
    for sc in args.scenarios:
        cfg = scenario_config(sc)
        print(f"\n## {sc}: traffic (reference controller, {cfg.duration:g} s, seeds 0-{args.seeds - 1})")
        print("| figure | value |\n|---|---|")
        for fig, val in traffic_rows(sc, run_traffic(sc, seeds, args.workers, args.batch),
                                     cfg.road.lanes_count):
            print(f"| {fig} | {val} |")
        if args.methods:
            print(f"\n## {sc}: platoon (episodes end at the first platoon collision)")
            print("| method | collision rate [Wilson 95 %] | platoon speed [m/s] | "
                  "collisions by kind | room to move 2 s before |\n|---|---|---|---|---|")
            for row in method_rows(run_methods(sc, args.methods, seeds, args.workers),
                                   args.methods):
                print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
