"""PPO learns the upper layer's decision on a task whose right answer is known.

The task: grdf/PlatoonReorg-v0 in Case 2 with the hard brake early (2-3 s) in 8 s episodes
(20 decisions), RRL's lower layer, and the incentive r_ri weighted 3 (instead of 0.5) so that
the decision matters: splitting pays only once the leader's TTC tau0 has fallen below 5 s and
costs while the road ahead is free, so the right configuration is "one platoon until the car
ahead brakes, then split".  A short PPO run (grdf.rl.train, 6 144 steps) must beat both a
never-split and a uniformly random policy on held-out seeds by a clear margin: the scripted
rule "split when tau0 < 5 s" scores 9.8 per episode on the held-out seeds below, never-split
4.0 and random -10.0 (measured), so a policy that learnt the rule's timing has about 6 to
spare over never-split.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from grdf.rl import REORG_ENV_ID
from grdf.rl.evaluation import evaluate
from grdf.rl.reorg_env import ReorgEnvConfig
from grdf.rl.reorg_reward import ReorgRewardParams
from grdf.rl.tasks import TrainTask, get_task, register_task
from grdf.sim.config import HardBrakeConfig
from grdf.sim.scenarios import scenario_config

pytest.importorskip("stable_baselines3")

DURATION = 8.0  # [s]


def _config() -> ReorgEnvConfig:
    sim = dataclasses.replace(scenario_config("hard-brake", duration=DURATION),
                              hard_brake=HardBrakeConfig(enabled=True, time_range=(2.0, 3.0)))
    return ReorgEnvConfig(scenario="hard-brake", duration=DURATION, lower="rrl", sim=sim,
                          reorg=ReorgRewardParams(w_incentive=3.0))


def _kwargs(scenario: str, duration: float, changes: Mapping[str, Any]) -> dict:
    del scenario, duration, changes
    return {"config": _config()}


register_task(TrainTask("test-early-brake", REORG_ENV_ID, _kwargs, get_task("rrl").describe,
                        "test: split once the car ahead brakes"))


@pytest.mark.slow
def test_a_short_ppo_run_beats_never_split_and_random(tmp_path: Path) -> None:
    from grdf.rl.policy import load_policy
    from grdf.rl.train import PPOParams, TrainConfig, train

    config = TrainConfig(method="test-early-brake", scenarios=("hard-brake",),
                         duration=DURATION, steps=6144, envs=8, workers=1, seed=0,
                         ppo=PPOParams(learning_rate=1e-3, n_steps=32),
                         eval_every=10**6, eval_episodes=0, checkpoint_every=10**6)
    res = train(config, tmp_path / "run", progress=False)
    assert res.finished and res.policy is not None
    policy = load_policy(res.policy)
    kw = [_kwargs("hard-brake", DURATION, {})]
    rng = np.random.default_rng(0)
    episodes, first = 16, 5000  # held out: training used seeds 0..7 and their successors

    def score(predict) -> float:
        return evaluate(predict, REORG_ENV_ID, kw, episodes, first).mean_reward

    trained = score(policy.predict)
    never = score(lambda obs: np.zeros(len(obs), dtype=np.int64))
    random = score(lambda obs: rng.integers(0, 4, size=len(obs)))
    assert trained > never + 1.0, (trained, never, random)
    assert trained > random + 3.0, (trained, never, random)
