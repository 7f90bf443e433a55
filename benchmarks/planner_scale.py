"""Cost of the batched lattice planner per request, by batch size, on recorded training calls.

    python benchmarks/planner_scale.py [--envs 8] [--steps 40] [--sizes 3 6 12 24]

Steps :class:`grdf.rl.reorg_env.PlatoonReorgVectorEnv` (grdf lower layer, cut-in) with
random configurations, records every ``plan_batch`` call the execution layer makes (after
the first 10), then replans the recorded requests in batches of each size and prints the
CPU time per request and per call.  A cost per request that stays flat as batches grow
means the planner's time is its work, not its per-call overhead (docs/speed.md).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from gymnasium.spaces import Discrete

import grdf.control.platoon as platoon
from grdf.planning.batch import plan_batch
from grdf.rl.reorg_env import PlatoonReorgVectorEnv, ReorgEnvConfig


def recorded_calls(envs: int, steps: int) -> list[tuple[list[Any], Any]]:
    """The (requests, parameters) of the training loop's planner calls."""
    calls: list[tuple[list[Any], Any]] = []

    def record(reqs: Any, params: Any) -> Any:
        calls.append((list(reqs), params))
        return plan_batch(reqs, params)

    env = PlatoonReorgVectorEnv(envs, ReorgEnvConfig(lower="grdf", scenario="cut-in"))
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    saved, platoon.plan_batch = platoon.plan_batch, record  # type: ignore[assignment]
    space = env.single_action_space
    assert isinstance(space, Discrete)
    try:
        for _ in range(steps):
            env.step(rng.integers(0, int(space.n), envs))
    finally:
        platoon.plan_batch = saved  # type: ignore[assignment]
        env.close()
    return calls[10:]


def main() -> None:
    """Parse the options, record the calls and print the cost per batch size."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--sizes", type=int, nargs="+", default=[3, 6, 12, 24])
    args = ap.parse_args()
    calls = recorded_calls(args.envs, args.steps)
    print(f"{len(calls)} calls, {np.mean([len(r) for r, _ in calls]):.1f} requests per call")
    for size in args.sizes:
        t0, n_req = time.process_time(), 0
        for reqs, params in calls:
            for s in range(0, len(reqs) - size + 1, size):
                plan_batch(reqs[s : s + size], params)
                n_req += size
        dt = time.process_time() - t0
        print(f"batches of {size:2d}: {1000 * dt / max(n_req, 1):.3f} ms per request, "
              f"{1000 * dt * size / max(n_req, 1):.2f} ms per call")


if __name__ == "__main__":
    main()
