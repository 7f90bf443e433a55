"""Digests of the execution layer's results, to show a speed-up changes no bit.

    python benchmarks/planner_digest.py [--seeds 3] [--episodes 3] [--steps 200]
                                        [--cross-check]

Prints one SHA-256 per part and one over all of them:

* ``env <scenario>``: ``grdf.rl.env.PlatoonEnv`` ("lanes" actions) on seeds 0..seeds-1 of
  cut-in and hard-brake, ``--steps`` env steps each with actions drawn from a generator
  seeded by the episode seed (reset on the next seed when an episode ends); hashed:
  observation, reward, flags, every vehicle's state and every CAV's latest plan;
* ``eval <scenario> <method>``: the records of ``grdf evaluate`` (siplc, suplc,
  keep-lane; seeds 0..episodes-1, run as ``grdf evaluate`` runs them, in one
  SimulatorBatch per method) without their timing-free fields changed: each record's JSON
  line, episode digest included.

Run it on the unchanged code, keep the output, and compare after a change: equal
digests mean bit-identical episodes.  ``--cross-check`` also checks, on every batched
planner call the runs make (if the planner has ``plan_batch``), that each result equals
``plan`` on the same request field by field, bit for bit, and prints how many were checked.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from typing import Any

import numpy as np
from digest_util import STATE_FIELDS, update_hash

import grdf.planning
from grdf.baselines.registry import make_controller
from grdf.eval.runner import EvalJob, episode_record
from grdf.planning import lattice
from grdf.rl.env import PlatoonEnv, PlatoonEnvConfig
from grdf.sim.batch import SimulatorBatch
from grdf.sim.episode import run_batch
from grdf.sim.scenarios import scenario_config

SCENARIOS = ("cut-in", "hard-brake")
METHODS = ("siplc", "suplc", "keep-lane")


def _hash_plans(h: Any, plans: Any) -> None:
    """Every field of every PlanResult."""
    for p in plans:
        update_hash(h, *(getattr(p, k) for k in ("t", "s", "s_d", "s_dd", "d", "d_d", "d_dd")))
        h.update(repr((p.cost, p.emergency, p.reason, p.n_candidates, p.n_feasible,
                       p.follow_feasible)).encode())


def env_digest(scenario: str, seeds: int, steps: int) -> str:
    """SHA-256 of ``steps`` PlatoonEnv steps on each seed 0..seeds-1."""
    h = hashlib.sha256()
    for seed in range(seeds):
        env = PlatoonEnv(PlatoonEnvConfig(scenario=scenario))
        obs, _ = env.reset(seed=seed)
        update_hash(h, obs)
        rng = np.random.default_rng(seed)
        for _ in range(steps):
            action = rng.integers(0, 3, env.action_space.shape)
            obs, reward, term, trunc, _ = env.step(action)
            update_hash(h, obs, np.float64(reward), np.array([term, trunc]))
            inp = env.driver.inp
            assert inp is not None
            update_hash(h, *(getattr(inp, k) for k in STATE_FIELDS))
            _hash_plans(h, env.controller.plans)
            if term or trunc:
                seed_next = seed + 1000
                obs, _ = env.reset(seed=seed_next)
                update_hash(h, obs)
    return h.hexdigest()


def eval_digest(scenario: str, method: str, episodes: int) -> str:
    """SHA-256 of the JSON records of ``episodes`` seeded episodes (as grdf evaluate)."""
    cfg = scenario_config(scenario)
    jobs = [EvalJob(method, k) for k in range(episodes)]
    logs = run_batch(SimulatorBatch(cfg, len(jobs)),
                     [make_controller(j.method, cfg) for j in jobs], [j.seed for j in jobs])
    h = hashlib.sha256()
    for job, log in zip(jobs, logs):
        rec = episode_record(job, log, cfg.road.lane_width)
        h.update(json.dumps(rec, sort_keys=True).encode())
        h.update(log.digest().encode())
    return h.hexdigest()


class _CrossCheck:
    """Wraps plan_batch: every result must equal plan() on its request."""

    def __init__(self) -> None:
        self.batch = getattr(grdf.planning, "plan_batch", None)
        self.plan: Any = lattice.plan
        self.calls = 0

    def __call__(self, requests: Any, params: Any = None) -> Any:
        assert self.batch is not None
        out = self.batch(requests, params)
        for req, got in zip(requests, out):
            want = self.plan(*req, params)
            for name, a, b in zip(got._fields, got, want):
                same = (np.array_equal(a, np.asarray(b)) and a.dtype == np.asarray(b).dtype
                        if isinstance(a, np.ndarray) else a == b)
                if not same:
                    raise AssertionError(f"plan_batch differs from plan in {name}: {req}")
            self.calls += 1
        return out


def main(argv: list[str] | None = None) -> None:
    """Print the digests."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=3, help="env seeds per scenario")
    ap.add_argument("--steps", type=int, default=200, help="env steps per seed")
    ap.add_argument("--episodes", type=int, default=3, help="evaluate episodes per method")
    ap.add_argument("--cross-check", action="store_true",
                    help="check plan_batch against plan on every batched call")
    args = ap.parse_args(argv)
    check = _CrossCheck() if args.cross_check else None
    if check is not None and check.batch is not None:
        import grdf.control.platoon as platoon

        if hasattr(platoon, "plan_batch"):  # where the execution layer calls it
            platoon.plan_batch = check
    total = hashlib.sha256()
    for scenario in SCENARIOS:
        d = env_digest(scenario, args.seeds, args.steps)
        print(f"env  {scenario:10s}          {d}", flush=True)
        total.update(d.encode())
    for scenario in SCENARIOS:
        for method in METHODS:
            d = eval_digest(scenario, method, args.episodes)
            print(f"eval {scenario:10s} {method:9s} {d}", flush=True)
            total.update(d.encode())
    print(f"all                             {total.hexdigest()}")
    if check is not None:
        print(f"cross-checked plan_batch == plan on {check.calls} requests")


if __name__ == "__main__":
    main()
