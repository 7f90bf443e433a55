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


def test_same_step_autoreset_equals_lone_envs_reset_at_once() -> None:
    # SAME_STEP: the step that ends an episode returns the next episode's first
    # observation and the ended one's last in info["final_obs"] (Gymnasium's convention).
    config = PlatoonEnvConfig(scenario="hard-brake", duration=1.2)
    venv = PlatoonVectorEnv(2, config, autoreset_mode="SameStep")
    assert venv.metadata["autoreset_mode"].value == "SameStep"
    venv.action_space.seed(1)  # the same actions on every run
    actions = [venv.action_space.sample() for _ in range(13)]
    obs, _ = venv.reset(seed=3)
    lone = [PlatoonEnv(config) for _ in range(2)]
    want = [env.reset(seed=3 + b)[0] for b, env in enumerate(lone)]
    np.testing.assert_array_equal(obs, np.stack(want))
    ends = 0
    for a in actions:
        obs, rew, term, trunc, info = venv.step(a)
        for b, env in enumerate(lone):
            o, r, t, u, _ = env.step(a[b])
            assert (rew[b], term[b], trunc[b]) == (r, t, u)
            if t or u:
                ends += 1
                np.testing.assert_array_equal(info["final_obs"][b], o)
                assert info["_final_info"][b] and "reward_terms" in info["final_info"]
                o, _ = env.reset()
            np.testing.assert_array_equal(obs[b], o)
    assert ends >= 4


def test_a_start_state_and_the_same_actions_replay_an_env() -> None:
    # The replay contract of training checkpoints: start env 1 again from the generator
    # state its episode began with, take the same actions, get the same observations;
    # env 0 is not touched by the masked reset.
    config = PlatoonEnvConfig(duration=4.0)
    venv = PlatoonVectorEnv(2, config, autoreset_mode="SameStep")
    venv.reset(seed=7)
    start = venv.start_states[1]
    venv.action_space.seed(2)
    actions = [venv.action_space.sample() for _ in range(6)]
    seen = [venv.step(a)[0] for a in actions]
    before = seen[-1][0].copy()
    obs, info = venv.reset(options={"reset_mask": np.array([False, True]),
                                    "start_states": [None, start]})
    np.testing.assert_array_equal(obs[0], before)
    assert info["_time"].tolist() == [False, True]
    for a, want in zip(actions, seen):
        np.testing.assert_array_equal(venv.step(a)[0][1], want[1])
    assert venv.start_states[1] == start
    with pytest.raises(ConfigError, match="autoreset_mode"):
        PlatoonVectorEnv(1, config, autoreset_mode="Disabled")
    with pytest.raises(ConfigError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([True])})
