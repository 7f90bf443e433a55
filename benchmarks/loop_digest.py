"""Digests of the training loop's vector envs, to show a speed-up changes no bit.

    python benchmarks/loop_digest.py [--envs 4] [--steps 80] [--duration 10] [--case NAME]

Prints one SHA-256 per case and one over all of them.  A case is a vector env stepped
``--steps`` times from ``reset(seed=0)`` with actions drawn from a generator seeded by the
case's index (episodes last ``--duration`` s, so the envs cross episode ends and their
automatic resets):

* ``reorg <lower> <scenario>``: :class:`grdf.rl.reorg_env.PlatoonReorgVectorEnv` with the
  lower layer ``grdf``, ``grdf-gt`` or ``rrl`` on cut-in and hard-brake (``NEXT_STEP``
  autoreset; the grdf cases on cut-in also once with ``SAME_STEP``);
* ``lanes <scenario>``: :class:`grdf.rl.vector.PlatoonVectorEnv`, "lanes" actions.

Hashed per step: observations, rewards, terminated and truncated flags, every info entry
that is a number or an array (``reward_terms`` per env included, and ``final_obs`` /
``final_info`` in ``SAME_STEP`` mode) and every vehicle's state in the batch.  Run it on
the unchanged code, keep the output, compare after a change: equal digests mean
bit-identical training episodes.
"""

from __future__ import annotations

import argparse
import hashlib
from typing import Any

import numpy as np
from digest_util import STATE_FIELDS, update_hash

from grdf.rl.env import PlatoonEnvConfig
from grdf.rl.reorg_env import PlatoonReorgVectorEnv, ReorgEnvConfig
from grdf.rl.vector import PlatoonVectorEnv

SCENARIOS = ("cut-in", "hard-brake")
LOWERS = ("grdf", "grdf-gt", "rrl")


def _hash_info(h: Any, info: Any) -> None:
    """Every number, string, flag and array of a (nested) info dict, keys sorted."""
    if isinstance(info, dict):
        for k in sorted(info):
            h.update(str(k).encode())
            _hash_info(h, info[k])
    elif isinstance(info, (list, tuple)):
        for v in info:
            _hash_info(h, v)
    elif isinstance(info, np.ndarray) and info.dtype == object:
        for v in info.tolist():
            _hash_info(h, v)
    elif isinstance(info, (np.ndarray, np.generic, bool, int, float)):
        update_hash(h, info)
    elif info is None or isinstance(info, str):
        h.update(repr(info).encode())
    else:
        raise TypeError(f"cannot hash an info entry of type {type(info).__name__}")


def cases() -> list[tuple[str, Any, str]]:
    """(name, vector-env class + config, autoreset mode) of every case."""
    out: list[tuple[str, Any, str]] = []
    for lower in LOWERS:
        for scenario in SCENARIOS:
            out.append((f"reorg {lower} {scenario}", (PlatoonReorgVectorEnv, ReorgEnvConfig,
                                                      {"lower": lower, "scenario": scenario}),
                        "NextStep"))
    out.append(("reorg grdf cut-in same-step", (PlatoonReorgVectorEnv, ReorgEnvConfig,
                                                {"lower": "grdf", "scenario": "cut-in"}),
                "SameStep"))
    for scenario in SCENARIOS:
        out.append((f"lanes {scenario}", (PlatoonVectorEnv, PlatoonEnvConfig,
                                          {"scenario": scenario}), "NextStep"))
    return out


def case_digest(index: int, spec: Any, mode: str, envs: int, steps: int,
                duration: float) -> str:
    """SHA-256 of ``steps`` vector steps of one case."""
    env_cls, cfg_cls, kwargs = spec
    env = env_cls(envs, cfg_cls(duration=duration, **kwargs), autoreset_mode=mode)
    h = hashlib.sha256()
    obs, info = env.reset(seed=100 * index)
    update_hash(h, obs)
    _hash_info(h, info)
    rng = np.random.default_rng(index)
    space = env.single_action_space
    high = np.asarray(space.nvec if hasattr(space, "nvec") else space.n)  # exclusive bounds
    for _ in range(steps):
        actions = np.stack([rng.integers(0, high) for _ in range(envs)])
        obs, reward, term, trunc, info = env.step(actions)
        update_hash(h, obs, reward, term, trunc)
        _hash_info(h, info)
        update_hash(h, *(getattr(env.batch.v, k) for k in STATE_FIELDS))
    return h.hexdigest()


def main(argv: list[str] | None = None) -> None:
    """Print the digests."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--envs", type=int, default=4, help="envs per vector env")
    ap.add_argument("--steps", type=int, default=80, help="vector steps per case")
    ap.add_argument("--duration", type=float, default=10.0, help="[s] episode length")
    ap.add_argument("--case", action="append", help="only these cases (by name)")
    args = ap.parse_args(argv)
    total = hashlib.sha256()
    for index, (name, spec, mode) in enumerate(cases()):
        if args.case and name not in args.case:
            continue
        d = case_digest(index, spec, mode, args.envs, args.steps, args.duration)
        print(f"{name:30s} {d}", flush=True)
        total.update(d.encode())
    print(f"{'all':30s} {total.hexdigest()}")


if __name__ == "__main__":
    main()
