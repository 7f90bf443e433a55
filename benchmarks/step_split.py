"""Where the CPU of one training env step goes, without a profiler's overhead.

    python benchmarks/step_split.py [--envs 8] [--steps 120] [--warmup 10]
                                    [--scenario cut-in] [--lower grdf] [--seed 5]

Steps :class:`grdf.rl.reorg_env.PlatoonReorgVectorEnv` (the env ``grdf train`` trains on)
with random configurations and times each part of the loop with ``time.process_time``. The
parts are the public calls a vector-env step makes, wrapped for this run only:

* the lower layer (``ReorganisingController.prepare``: observe, configure, decide);
* the lattice planner (``plan_together``, all envs' CAVs in one call);
* tracking (``track_together``);
* the simulator (``SimulatorBatch.step_driven``);
* the upper layer's observation and reward (``ReorgDriver.observe`` and ``score``);
* everything else (the vector env's own code, the LLPF channel, requests, glue).

The figures are ms of CPU per env step (one env's decision period). The rows do not overlap,
so they add up to the total. The wrappers cost about a microsecond a call, so the split is
close to the unwrapped loop's.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium.spaces import Discrete

import grdf.control.together as together
import grdf.rl.env as rl_env
from grdf.control.reorganise import ReorganisingController
from grdf.rl.reorg_env import PlatoonReorgVectorEnv, ReorgDriver, ReorgEnvConfig
from grdf.sim.batch import SimulatorBatch


def timed(fn: Callable[..., Any], key: str, acc: dict[str, float]) -> Callable[..., Any]:
    """``fn`` adding its process time to ``acc[key]`` at each call."""

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t = time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[key] = acc.get(key, 0.0) + time.process_time() - t

    return wrapper


def wrap_parts(acc: dict[str, float]) -> None:
    """Replace the loop's parts by timed versions (for the rest of this process)."""
    parts = ((ReorganisingController, "prepare", "lower layer"),
             (together, "plan_together", "planner"),
             (rl_env, "track_together", "tracking"),
             (SimulatorBatch, "step_driven", "simulator"),
             (ReorgDriver, "observe", "observation"),
             (ReorgDriver, "score", "reward"))  # fmt: skip
    for owner, name, key in parts:
        setattr(owner, name, timed(getattr(owner, name), key, acc))


def main() -> None:
    """Parse the options, step the env and print the split."""
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", type=int, default=8, help="[-] K envs in one batch")
    ap.add_argument("--steps", type=int, default=120, help="[-] measured env steps")
    ap.add_argument("--warmup", type=int, default=10, help="[-] env steps before measuring")
    ap.add_argument("--scenario", default="cut-in", help="cut-in or hard-brake")
    ap.add_argument("--lower", default="grdf", help="grdf, grdf-gt or rrl")
    ap.add_argument("--seed", type=int, default=5, help="[-] reset seed")
    args = ap.parse_args()
    acc: dict[str, float] = {}
    wrap_parts(acc)
    env = PlatoonReorgVectorEnv(args.envs, ReorgEnvConfig(lower=args.lower,
                                                          scenario=args.scenario))
    env.reset(seed=args.seed)
    rng = np.random.default_rng(0)
    space = env.single_action_space
    assert isinstance(space, Discrete)
    n = int(space.n)
    for _ in range(args.warmup):
        env.step(rng.integers(0, n, args.envs))
    acc.clear()
    t = time.process_time()
    for _ in range(args.steps):
        env.step(rng.integers(0, n, args.envs))
    total = time.process_time() - t
    per = args.steps * args.envs
    print(f"{args.envs} envs, {args.scenario}, lower layer {args.lower}: "
          f"{total / per * 1e3:.2f} ms CPU per env step")
    acc["rest"] = total - sum(acc.values())
    for key, v in acc.items():
        print(f"  {key:12s} {v / per * 1e3:6.2f} ms  {v / total:5.1%}")


if __name__ == "__main__":
    main()
