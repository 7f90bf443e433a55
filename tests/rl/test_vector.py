"""PlatoonVectorEnv: env b equals a lone PlatoonEnv seeded seed + b, across autoresets."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.errors import ConfigError
from grdf.rl import PlatoonEnv, PlatoonEnvConfig
from grdf.rl.vector import PlatoonVectorEnv


def _lone_run(config: PlatoonEnvConfig, seed: int, actions: list[np.ndarray]) -> list[tuple]:
    """A lone env under NEXT_STEP autoreset semantics: (obs, reward, terminated, truncated)."""
    env = PlatoonEnv(config)
    obs, _ = env.reset(seed=seed)
    out = [(obs, 0.0, False, False)]
    done = False
    for a in actions:
        if done:
            obs, _ = env.reset()
            r, term, trunc = 0.0, False, False
        else:
            obs, r, term, trunc, _ = env.step(a)
        out.append((obs, r, term, trunc))
        done = term or trunc
    return out


@pytest.mark.parametrize("action_type", ["continuous", "lanes"])
def test_vector_envs_equal_lone_envs_across_autoresets(action_type: str) -> None:
    # 1.2 s episodes (6 decision periods): 14 steps cross two automatic resets per env
    config = PlatoonEnvConfig(scenario="hard-brake", duration=1.2, action_type=action_type)
    venv = PlatoonVectorEnv(3, config)
    rng = np.random.default_rng(0)
    venv.action_space.seed(0)  # the same actions, and so the same test, on every run
    actions = [venv.action_space.sample() for _ in range(14)]
    if action_type == "continuous":
        actions = [np.clip(rng.normal(0.2, 0.3, a.shape), -1, 1).astype(np.float32)
                   for a in actions]
    obs, _ = venv.reset(seed=10)
    got = [[(obs[b], 0.0, False, False)] for b in range(3)]
    resets = 0
    for a in actions:
        obs, rew, term, trunc, info = venv.step(a)
        resets += int((term | trunc).sum())
        for b in range(3):
            got[b].append((obs[b], rew[b], term[b], trunc[b]))
    assert resets >= 6
    for b in range(3):
        want = _lone_run(config, 10 + b, [a[b] for a in actions])
        for (o1, r1, t1, u1), (o2, r2, t2, u2) in zip(got[b], want):
            np.testing.assert_array_equal(o1, o2)
            assert (r1, t1, u1) == (r2, t2, u2)


def test_vector_spaces_and_bad_input() -> None:
    venv = PlatoonVectorEnv(2, PlatoonEnvConfig(duration=1.0))
    obs, info = venv.reset(seed=0)
    assert obs.shape[0] == 2 and obs.shape[1:] == venv.single_observation_space.shape
    assert venv.observation_space.contains(obs)
    assert "time" in info and info["time"].shape == (2,)
    with pytest.raises(ConfigError, match="num_envs"):
        PlatoonVectorEnv(0)
    with pytest.raises(ConfigError, match="seed"):
        venv.reset(seed=[1, 2, 3])
