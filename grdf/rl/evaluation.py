"""A policy on fixed held-out seeds: collision rate, mean speed, mean episode reward.

Runs one episode per seed, all seeds of a scenario batched in one vector env
(:class:`grdf.rl.shards.EnvBlock`), with a deterministic policy.  Used by the training
loop's periodic evaluation and for shipped policies; needs no torch.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from grdf.rl.shards import EnvBlock, unbatch_info

Predict = Callable[[np.ndarray], np.ndarray]


class EvalResult(NamedTuple):
    """Means over the evaluation episodes."""

    collision_rate: float  # [-] share of episodes ending in a platoon collision
    mean_speed: float  # [m/s] per-episode mean platoon speed, averaged
    mean_reward: float  # [-] undiscounted episode return, averaged
    episodes: int


class EpisodeOutcome(NamedTuple):
    """One evaluation episode."""

    collided: bool
    mean_speed: float  # [m/s]
    episode_return: float


def run_episodes(predict: Predict, env_id: str, kwargs: Mapping[str, Any],
                 seeds: Sequence[int]) -> list[EpisodeOutcome]:
    """One episode per seed of ``env_id`` (batched), driven by ``predict``."""
    venv = EnvBlock(env_id, len(seeds), dict(kwargs)).make()
    try:
        obs, _ = venv.reset(seed=[int(s) for s in seeds])  # type: ignore[arg-type]
        n = len(seeds)
        running = np.ones(n, dtype=bool)
        returns, speed_sum, steps = np.zeros(n), np.zeros(n), np.zeros(n)
        collided = np.zeros(n, dtype=bool)
        while running.any():
            obs, reward, term, trunc, info = venv.step(predict(obs))
            for b in np.flatnonzero(running).tolist():
                done = bool(term[b] or trunc[b])
                step_info = unbatch_info(info["final_info"] if done else info, b)
                returns[b] += reward[b]
                speed_sum[b] += step_info["mean_speed"]
                steps[b] += 1
                if done:
                    collided[b] = bool(step_info["platoon_crashed"])
                    running[b] = False
    finally:
        venv.close()
    return [EpisodeOutcome(bool(collided[b]), float(speed_sum[b] / steps[b]),
                           float(returns[b])) for b in range(n)]


def summarise(outcomes: Sequence[EpisodeOutcome]) -> EvalResult:
    """Means over episodes."""
    return EvalResult(float(np.mean([o.collided for o in outcomes])),
                      float(np.mean([o.mean_speed for o in outcomes])),
                      float(np.mean([o.episode_return for o in outcomes])), len(outcomes))


def evaluate(predict: Predict, env_id: str, kwargs_per_scenario: Sequence[Mapping[str, Any]],
             episodes: int, first_seed: int) -> EvalResult:
    """``episodes`` episodes per scenario on seeds ``first_seed ...``, pooled."""
    seeds = list(range(first_seed, first_seed + episodes))
    outcomes = [o for kw in kwargs_per_scenario for o in run_episodes(predict, env_id, kw, seeds)]
    return summarise(outcomes)
