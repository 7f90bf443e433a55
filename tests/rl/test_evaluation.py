"""Held-out evaluation: batched episodes give what lone episodes give, pooled over scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.rl import ENV_ID, PlatoonEnv, PlatoonEnvConfig
from grdf.rl.evaluation import evaluate, run_episodes


def _throttle(obs: np.ndarray) -> np.ndarray:
    """Full throttle for every CAV, whatever it sees: in the hard-brake scenario it
    runs into the car ahead within about 3-4.5 s (seeds 101 and 103 before 4.2 s)."""
    obs = np.asarray(obs)
    act = np.zeros((*obs.shape[:-2], 3, 2), dtype=np.float32)
    act[..., 0] = 1.0
    return act


def _lone(config: PlatoonEnvConfig, seed: int) -> tuple[bool, float, float]:
    """The same episode in a lone env, counted by hand."""
    env = PlatoonEnv(config)
    obs, _ = env.reset(seed=seed)
    ret, speeds = 0.0, []
    while True:
        obs, r, term, trunc, info = env.step(_throttle(obs))
        ret += r
        speeds.append(info["mean_speed"])
        if term or trunc:
            return bool(info["platoon_crashed"]), float(np.mean(speeds)), ret


def test_batched_evaluation_episodes_equal_lone_episodes() -> None:
    config = PlatoonEnvConfig(scenario="hard-brake", duration=4.2, action_type="continuous")
    seeds = [100, 101, 102, 103]
    got = run_episodes(_throttle, ENV_ID, {"config": config}, seeds)
    want = [_lone(config, s) for s in seeds]
    for g, (crashed, speed, ret) in zip(got, want):
        assert g.collided == crashed
        assert g.mean_speed == pytest.approx(speed, rel=1e-12)
        assert g.episode_return == pytest.approx(ret, rel=1e-9)
    assert 0 < sum(g.collided for g in got) < len(seeds)  # both outcomes occur


def test_evaluation_pools_the_scenarios() -> None:
    kw = [{"config": PlatoonEnvConfig(scenario=s, duration=1.0, action_type="continuous")}
          for s in ("free", "hard-brake")]
    res = evaluate(_throttle, ENV_ID, kw, episodes=2, first_seed=5)
    parts = [run_episodes(_throttle, ENV_ID, k, [5, 6]) for k in kw]
    assert res.episodes == 4
    assert res.mean_speed == pytest.approx(np.mean([o.mean_speed for p in parts for o in p]))
