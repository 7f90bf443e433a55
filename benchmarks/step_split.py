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
from collections.abc import Callable, Iterator
from contextlib import contextmanager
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


PARTS = (  # (owner, attribute, part): the public calls one vector-env step makes
    (ReorganisingController, "prepare", "lower layer"),
    (together, "plan_together", "planner"),
    (rl_env, "track_together", "tracking"),
    (SimulatorBatch, "step_driven", "simulator"),
    (ReorgDriver, "observe", "observation"),
    (ReorgDriver, "score", "reward"),
)


@contextmanager
def timed_parts() -> Iterator[dict[str, float]]:
    """The loop's parts replaced by timed versions while the block runs; yields the dict
    of CPU seconds per part they add to (the originals are back after the block)."""
    acc: dict[str, float] = {}
    saved = [(owner, name, owner.__dict__[name]) for owner, name, _ in PARTS]
    try:
        for owner, name, key in PARTS:
            setattr(owner, name, timed(getattr(owner, name), key, acc))
        yield acc
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)


def split(envs: int, steps: int, warmup: int, config: ReorgEnvConfig, seed: int
          ) -> tuple[float, dict[str, float]]:  # fmt: skip
    """[s] CPU time of ``steps`` steps of ``envs`` envs with random configurations (after
    ``warmup`` steps), and the CPU seconds of each part, "rest" included."""
    with timed_parts() as acc:
        env = PlatoonReorgVectorEnv(envs, config)
        env.reset(seed=seed)
        space = env.single_action_space
        assert isinstance(space, Discrete)
        rng = np.random.default_rng(0)
        for _ in range(warmup):
            env.step(rng.integers(0, int(space.n), envs))
        acc.clear()
        t = time.process_time()
        for _ in range(steps):
            env.step(rng.integers(0, int(space.n), envs))
        total = time.process_time() - t
        parts = dict(acc)
    parts["rest"] = total - sum(parts.values())
    return total, parts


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
    config = ReorgEnvConfig(lower=args.lower, scenario=args.scenario)
    total, parts = split(args.envs, args.steps, args.warmup, config, args.seed)
    per = args.steps * args.envs
    print(f"{args.envs} envs, {args.scenario}, lower layer {args.lower}: "
          f"{total / per * 1e3:.2f} ms CPU per env step")
    for key, v in parts.items():
        print(f"  {key:12s} {v / per * 1e3:6.2f} ms  {v / total:5.1%}")

if __name__ == "__main__":
    main()
