"""Time one lattice ``plan`` call for one car among 10, 40 and 100 vehicles, and
``plan_batch`` of a platoon's worth of requests against ``plan`` on each.

Usage: ``python benchmarks/planner.py [--calls 400] [--seed 0] [--batch 3]``

Layouts are drawn from a seeded generator on a 3-lane road (lane width 4 m):
vehicles are spread over each lane with random bumper gaps (no overlaps), at
random speeds around 25 m/s with small random accelerations and lateral drift;
the ego drives in the middle lane at 25 m/s with at least 15 m free ahead and
behind, and is asked to change to the left lane while following nothing.  The
figures printed are the median and 99th percentile wall time per call.  Then, on the same
layouts taken ``--batch`` at a time (the execution layer plans its CAVs together), one
``plan_batch`` call and one ``plan`` call per request, alternating which goes first:
median CPU time (``time.process_time``: on a crowded machine the wall time is mostly
waiting for a core) per request of each and the median of their ratio per group.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from grdf.bench import standalone
from grdf.cliargs import integer, seed
from grdf.planning import Decision, FrenetState, LatticeParams, Surroundings, plan, plan_batch

LANE_WIDTH = 4.0  # [m]
LANES = 3  # [-]


def random_layout(n: int, rng: np.random.Generator, span: float = 500.0) -> Surroundings:
    """n vehicles spread over 3 lanes around x = 0, none within 15 m of the ego (x=0, lane 1)."""
    per_lane = np.bincount(rng.integers(0, LANES, n), minlength=LANES)
    xs, ys = [], []
    for lane, m in enumerate(per_lane):
        if m == 0:
            continue
        # m positions on the lane with a minimum 10 m pitch, random otherwise
        slack = max(span - 10.0 * m, 0.0)
        pos = np.sort(rng.uniform(0.0, slack, m)) + 10.0 * np.arange(m) - span / 2
        if lane == 1:
            pos = np.where(np.abs(pos) < 15.0, pos + np.sign(pos + 1e-9) * 15.0, pos)
        xs.append(pos)
        ys.append(np.full(m, lane * LANE_WIDTH) + rng.normal(0.0, 0.2, m))
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    vx = rng.uniform(18.0, 30.0, n)
    vy = rng.normal(0.0, 0.3, n)
    ax = rng.normal(0.0, 0.8, n)
    return Surroundings(x, y, vx, vy, ax, np.full(n, 5.0), np.full(n, 2.0))


def time_plans(n: int, calls: int, seed: int, params: LatticeParams) -> np.ndarray:
    """Wall time [s] of ``calls`` plan calls, one fresh random layout each."""
    rng = np.random.default_rng(seed)
    ego = FrenetState(0.0, 25.0, 0.0, LANE_WIDTH, 0.0, 0.0)
    decision = Decision(target_d=0.0, ref_speed=25.0)
    layouts = [random_layout(n, rng) for _ in range(calls)]
    plan(ego, decision, layouts[0], params)  # warm-up
    times = np.empty(calls)
    n_emergency = 0
    for i, others in enumerate(layouts):
        t0 = time.perf_counter()
        res = plan(ego, decision, others, params)
        times[i] = time.perf_counter() - t0
        n_emergency += int(res.emergency)
    print(f"  ({n_emergency} of {calls} layouts gave the emergency trajectory)")
    return times


def time_batches(n: int, calls: int, seed: int, batch: int, params: LatticeParams
                 ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """CPU time [s] per request of plan_batch and of plan on the same groups of ``batch``
    requests (``calls`` layouts), one row per group."""
    rng = np.random.default_rng(seed)
    ego = FrenetState(0.0, 25.0, 0.0, LANE_WIDTH, 0.0, 0.0)
    decision = Decision(target_d=0.0, ref_speed=25.0)
    reqs = [(ego, decision, random_layout(n, rng)) for _ in range(calls)]
    groups = [reqs[i : i + batch] for i in range(0, calls - batch + 1, batch)]
    plan_batch(groups[0], params)  # warm-up (caches)
    t_batch, t_plan = np.empty(len(groups)), np.empty(len(groups))
    for i, grp in enumerate(groups):
        for which in ((0, 1) if i % 2 else (1, 0)):
            t0 = time.process_time()
            if which == 0:
                plan_batch(grp, params)
            else:
                for req in grp:
                    plan(*req, params)
            (t_batch if which == 0 else t_plan)[i] = (time.process_time() - t0) / len(grp)
    return t_batch, t_plan


DESCRIPTION = __doc__


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    ap.add_argument("--calls", type=integer(1, 1_000_000), default=400,
                    help="[-] timed plan calls per vehicle count, each on a fresh layout, "
                    "1..1000000")
    ap.add_argument("--seed", type=seed, default=0, help="[-] layout generator seed")
    ap.add_argument("--batch", type=integer(1, 64), default=3,
                    help="[-] requests per plan_batch call (the platoon's CAVs), 1..64")


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark from its own command line."""
    standalone(__name__, argv)


def run(args: argparse.Namespace) -> None:
    """Print the timing table."""
    params = LatticeParams()
    print(f"horizons {params.horizons} s, grid dt {params.dt} s")
    for n in (10, 40, 100):
        t = time_plans(n, args.calls, args.seed, params) * 1e3
        print(
            f"{n:4d} vehicles: median {np.median(t):.3f} ms, "
            f"p99 {np.percentile(t, 99):.3f} ms per plan call"
        )
    for n in (10, 40, 100):
        tb, tp = time_batches(n, max(args.calls, 2 * args.batch), args.seed, args.batch, params)
        print(
            f"{n:4d} vehicles, plan_batch of {args.batch}: median {np.median(tb) * 1e3:.3f} ms "
            f"CPU per request vs plan {np.median(tp) * 1e3:.3f} ms, ratio {np.median(tb / tp):.3f}"
        )


if __name__ == "__main__":
    main()
