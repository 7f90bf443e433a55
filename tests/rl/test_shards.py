"""Batched env shards and the SB3 VecEnv over them: SB3's own conventions, replay, layouts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.rl import ENV_ID, PlatoonEnv, PlatoonEnvConfig
from grdf.rl.shards import EnvBlock, EnvShard, split_blocks

sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

from grdf.rl.sb3_vec import ShardedVecEnv  # noqa: E402

CONFIG = PlatoonEnvConfig(scenario="hard-brake", duration=1.2)  # 6 decision periods


def _actions(n_envs: int, steps: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 3, (n_envs, 3)) for _ in range(steps)]


def test_sharded_env_steps_as_sb3s_dummy_vec_env_of_monitored_lone_envs() -> None:
    # The reference is SB3's own: DummyVecEnv over Monitor-wrapped lone PlatoonEnvs.
    # Envs 0 and 1 drive full throttle into the hard brake (terminated by a crash), env 2
    # holds back until the 10 s time limit (truncated).
    config = PlatoonEnvConfig(scenario="hard-brake", duration=10.0, action_type="continuous")
    ref = DummyVecEnv([lambda: Monitor(PlatoonEnv(config)) for _ in range(3)])
    ours = ShardedVecEnv([EnvBlock(ENV_ID, 2, {"config": config}),
                          EnvBlock(ENV_ID, 1, {"config": config})])
    ref.seed(11)
    ours.seed(11)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    act = np.zeros((3, 3, 2), dtype=np.float32)
    act[:2, :, 0], act[2, :, 0] = 1.0, -0.3
    ends = {True: 0, False: 0}  # by TimeLimit.truncated
    for _ in range(60):
        o1, r1, d1, i1 = ours.step(act)
        o2, r2, d2, i2 = ref.step(act)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for b in np.flatnonzero(d2):
            np.testing.assert_array_equal(i1[b]["terminal_observation"],
                                          i2[b]["terminal_observation"])
            assert i1[b]["TimeLimit.truncated"] == i2[b]["TimeLimit.truncated"]
            ends[i2[b]["TimeLimit.truncated"]] += 1
            assert i1[b]["episode"]["l"] == i2[b]["episode"]["l"]
            assert i1[b]["episode"]["r"] == pytest.approx(i2[b]["episode"]["r"], rel=1e-6)
    assert ends[True] >= 1 and ends[False] >= 2
    ours.close()


def test_state_taken_with_two_workers_restores_into_one_and_goes_on_bit_for_bit() -> None:
    blocks = [EnvBlock(ENV_ID, 3, {"config": PlatoonEnvConfig(duration=2.0)})]
    acts = _actions(3, 16, seed=1)
    two = ShardedVecEnv(blocks, workers=2)
    two.seed(5)
    two.reset()
    for a in acts[:7]:  # 7 steps: mid-episode, each env a different way into it
        two.step(a)
    state = two.get_state()
    assert [len(r.actions) for r in state] == [7, 7, 7]
    later = [two.step(a) for a in acts[7:]]  # crosses the 10-step episode end
    two.close()
    one = ShardedVecEnv(blocks, workers=1)
    np.testing.assert_array_equal(one.set_state(state), np.stack([r.last_obs for r in state]))
    for a, (obs, rew, done, _) in zip(acts[7:], later):
        o, r, d, _ = one.step(a)
        np.testing.assert_array_equal(o, obs)
        np.testing.assert_array_equal(r, rew)
        np.testing.assert_array_equal(d, done)
    assert any(d.any() for _, _, d, _ in later)
    one.close()


def test_replay_that_misses_its_recorded_observation_is_an_error() -> None:
    shard = EnvShard([EnvBlock(ENV_ID, 2, {"config": CONFIG})])
    shard.reset([0, 1])
    shard.step(np.zeros((2, 3), dtype=np.int64))
    state = shard.get_state()
    state[1] = state[1]._replace(last_obs=state[1].last_obs + 1.0)
    with pytest.raises(RuntimeError, match="env 1 did not replay"):
        EnvShard([EnvBlock(ENV_ID, 2, {"config": CONFIG})]).set_state(state)


@settings(max_examples=60, deadline=None)
@given(sizes=st.lists(st.integers(1, 9), min_size=1, max_size=4), parts=st.integers(1, 6))
def test_split_blocks_keeps_env_order_in_near_equal_shards(sizes: list[int], parts: int) -> None:
    blocks = [EnvBlock(f"id{k}", n, {"k": k}) for k, n in enumerate(sizes)]
    total = sum(sizes)
    if parts > total:
        with pytest.raises(ConfigError, match="workers"):
            split_blocks(blocks, parts)
        return
    shards = split_blocks(blocks, parts)
    per_shard = [sum(b.num_envs for b in s) for s in shards]
    assert max(per_shard) - min(per_shard) <= 1 and sum(per_shard) == total
    # Concatenated, the shards list every env of every block in the original order.
    flat = [(b.env_id, b.kwargs["k"]) for s in shards for b in s for _ in range(b.num_envs)]
    assert flat == [(f"id{k}", k) for k, n in enumerate(sizes) for _ in range(n)]


def test_bad_blocks() -> None:
    with pytest.raises(ConfigError, match="num_envs"):
        EnvBlock(ENV_ID, 0)
    with pytest.raises(ConfigError, match="env_id"):
        EnvBlock("grdf/Nope-v0", 1).make()
    with pytest.raises(ConfigError, match="blocks"):
        EnvShard([EnvBlock(ENV_ID, 1, {"config": CONFIG}),
                  EnvBlock(ENV_ID, 1, {"config": PlatoonEnvConfig(action_type="continuous")})])


@pytest.mark.parametrize("env_id", [ENV_ID, "grdf/PlatoonReorg-v0"])
def test_records_of_unequal_lengths_replay_into_a_fresh_shard(env_id: str) -> None:
    # Checkpoints hold every env mid-episode at a different step (episodes end at different
    # times); a fresh shard must replay each to its own recorded observation, including the
    # envs that wait on filler steps before their start (a resumed run, any worker count).
    from grdf.rl.reorg_env import ReorgEnvConfig

    config = (CONFIG if env_id == ENV_ID
              else ReorgEnvConfig(scenario="hard-brake", duration=2.4))
    shard = EnvShard([EnvBlock(env_id, 3, {"config": config})])
    shard.reset([0, 1, 2])
    space = shard.action_space
    space.seed(3)
    for _ in range(4):
        shard.step(np.stack([space.sample() for _ in range(3)]))
    full = shard.get_state()  # 4 steps each
    again = EnvShard([EnvBlock(env_id, 3, {"config": config})])
    shorter = EnvShard([EnvBlock(env_id, 3, {"config": config})])
    shorter.reset([0, 1, 2])
    shorter.step(np.stack([space.sample() for _ in range(3)]))
    mixed = [full[0], shorter.get_state()[1], full[2]]  # lengths 4, 1, 4
    np.testing.assert_array_equal(again.set_state(mixed), np.stack([r.last_obs for r in mixed]))
