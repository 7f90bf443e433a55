"""grdf/PlatoonReorg-v0: Gymnasium API, determinism, vector = lone, and the PolicySource that
rebuilds the env's observation inside ``grdf evaluate``."""

from __future__ import annotations

import dataclasses

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import grdf.rl  # noqa: F401  (registers the env ids)
from grdf.errors import ConfigError
from grdf.game.configurations import configuration_from_index, n_configurations
from grdf.rl.policy import Dense, NumpyPolicy
from grdf.rl.reorg_env import PlatoonReorgEnv, PlatoonReorgVectorEnv, ReorgEnvConfig
from grdf.rl.reorg_policy import PolicySource, env_config_of

SHORT = ReorgEnvConfig(scenario="hard-brake", duration=2.4)  # 6 decisions of 0.4 s


def test_env_checker_passes_and_spaces_follow_eq_7() -> None:
    env = gymnasium.make("grdf/PlatoonReorg-v0", config=SHORT)
    check_env(env.unwrapped, skip_render_check=True)
    n = SHORT.sim_config().platoon.size
    assert env.action_space == gymnasium.spaces.Discrete(2 ** (n - 1))
    # Eq. 8 rows (members + K nearest) and the upper layer's state row
    assert env.observation_space.shape == (n + SHORT.observation.k_nearest + 1, 10)


def _episode(config: ReorgEnvConfig, seed: int, actions: list[int]) -> list[tuple]:
    env = PlatoonReorgEnv(config)
    obs, _ = env.reset(seed=seed)
    out: list[tuple] = [(obs, 0.0, False, False, {})]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info["reward_terms"]))
        if term or trunc:
            break
    return out


def test_one_seed_fixes_the_episode_bit_for_bit() -> None:
    actions = [0, 3, 3, 1, 0, 0]
    a, b = _episode(SHORT, 7, actions), _episode(SHORT, 7, actions)
    for (o1, r1, t1, u1, _), (o2, r2, t2, u2, _) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1, u1) == (r2, t2, u2)
    c = _episode(SHORT, 8, actions)
    assert not all(np.array_equal(x[0], y[0]) for x, y in zip(a, c))


def test_reward_terms_add_up_to_eq_9_and_mark_the_trigger() -> None:
    steps = _episode(SHORT, 3, [0, 2, 2, 0, 0, 0])
    p, w = SHORT.reorg, SHORT.reward
    for k, (_, r, _, _, t) in enumerate(steps[1:], start=1):
        rr = p.w_frequency * t["r_rf"] + p.w_time * t["r_re"] + p.w_incentive * t["r_ri"]
        assert t["reorganisation"] == pytest.approx(rr)
        base = w.w_safety * t["safety"] + w.w_efficiency * t["efficiency"] \
            + w.w_discipline * t["discipline"]
        assert r == pytest.approx(base + p.w_reorg * rr)
        assert t["r_rf"] == (-1.0 if k == 2 else 0.0)  # only the 0 -> 2 step triggers
    assert steps[1][4]["r_ri"] == 0.0  # no split asked: no incentive
    # r_re is scored at the end of each 0.4 s period: -0.4 / 15 s after the trigger, then
    # -0.8 / 15 s; the split is asked back at step 4 but the road has not re-formed yet
    assert steps[2][4]["r_re"] == pytest.approx(-0.4 / 15)
    assert steps[3][4]["r_re"] == pytest.approx(-0.8 / 15)


def test_vector_env_equals_lone_envs_across_autoresets() -> None:
    venv = PlatoonReorgVectorEnv(2, SHORT)
    rng = np.random.default_rng(1)
    actions = rng.integers(0, PlatoonReorgEnv(SHORT).n_configurations, size=(9, 2))
    obs, _ = venv.reset(seed=20)
    got: list[list[tuple]] = [[(obs[b], 0.0)] for b in range(2)]
    for a in actions:
        obs, rew, term, trunc, _ = venv.step(a)
        for b in range(2):
            got[b].append((obs[b], rew[b]))
    for b in range(2):
        want = _episode(SHORT, 20 + b, [int(x) for x in actions[:, b]])
        for (o1, r1), (o2, r2, *_) in zip(got[b], want[:7]):  # 6 decisions, then a reset
            np.testing.assert_array_equal(o1, o2)
            assert r1 == r2


def _random_policy(env: PlatoonReorgEnv, seed: int = 0) -> NumpyPolicy:
    rng = np.random.default_rng(seed)
    d_in = int(np.prod(env.obs_shape))
    m = env.n_configurations
    hidden = (Dense(rng.normal(0, 0.3, (16, d_in)).astype(np.float32), np.zeros(16, np.float32)),)
    head = Dense(rng.normal(0, 3.0, (m, 16)).astype(np.float32), np.zeros(m, np.float32))
    vhead = Dense(np.zeros((1, 16), np.float32), np.zeros(1, np.float32))
    cfg = dataclasses.asdict(env.config)
    return NumpyPolicy(actor=hidden, action_head=head, critic=hidden, value_head=vhead,
                       activation="tanh", action_space={"kind": "discrete", "n": m},
                       observation_shape=env.obs_shape,
                       metadata={"env_config": {env.config.scenario: cfg}})


def test_policy_source_sees_what_the_env_observes_and_picks_the_same_configuration() -> None:
    # The evaluation runs the policy through PolicySource; it must rebuild the env's
    # observation (kinematics over the period, the reorganisation state row) exactly.
    config = ReorgEnvConfig(scenario="cut-in", duration=6.0)
    env = PlatoonReorgEnv(config)
    policy = _random_policy(env)
    source = PolicySource(policy, env_config_of(policy, "cut-in"))
    obs, _ = env.reset(seed=4)
    source.reset(env.driver.current(), np.random.default_rng(0))
    picked = set()
    for _ in range(15):
        action = int(policy.predict(obs))
        assert source.configuration(env.driver.current()) == action
        # the very observation, not only the action
        assert source.last_observation is not None
        np.testing.assert_array_equal(source.last_observation, obs)
        picked.add(action)
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            break
    assert len(picked) >= 2  # the check covered splits, not only the single platoon


def test_the_lower_layer_drives_the_configuration_the_action_names() -> None:
    env = PlatoonReorgEnv(ReorgEnvConfig(scenario="free", duration=4.0))
    env.reset(seed=0)
    n = env.sim.config.platoon.size
    last = n_configurations(n) - 1
    _, _, _, _, info = env.step(last)
    assert info["configuration"] == last
    assert configuration_from_index(n, last) == tuple((i,) for i in range(n))
    assert info["phase"] in ("split", "hold")
    assert info["n_triggers"] == 1


def test_bad_actions_and_configs_name_the_field() -> None:
    env = PlatoonReorgEnv(SHORT)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action"):
        env.step(99)
    with pytest.raises(ConfigError, match="lower"):
        ReorgEnvConfig(lower="nope")
    with pytest.raises(ConfigError, match="decide_every"):
        ReorgEnvConfig(decide_every=0)


def test_upper_observer_keeps_the_leaders_ttc_of_the_input_it_was_asked_about() -> None:
    from grdf.rl.reorg_env import UpperObserver
    from grdf.rl.reorg_reward import leader_ttc
    from grdf.sim.simulator import Simulator

    sim = Simulator(SHORT.sim_config())
    first = sim.reset(3)
    upper = UpperObserver(SHORT)
    upper.reset(first)
    assert upper.leader_ttc(first) == leader_ttc(first)
    n = SHORT.sim_config().platoon.size
    for _ in range(30):  # the gap to the car ahead changes
        sim.step(np.full(n, 2.0), np.zeros(n))
    later = sim.control_input()
    assert leader_ttc(later) != leader_ttc(first)
    assert upper.leader_ttc(later) == leader_ttc(later)
    # the observation's state row holds it (tau0 / ttc_cap, capped at 1)
    upper.advance(later, 30)
    obs = upper.observe(later, np.random.default_rng(0))
    cap = SHORT.observation.ttc_cap
    assert obs[-1, -1] == np.float32(min(leader_ttc(later), cap) / cap)


@pytest.mark.parametrize("env_id, config", [
    ("grdf/PlatoonReorg-v0", {"duration": 0.8}),  # 2 decisions of 0.4 s, then truncated
    ("grdf/Platoon-v0", {"duration": 0.4}),  # 2 env steps of 0.2 s
])
def test_stepping_an_ended_episode_is_refused_until_reset(env_id: str, config: dict) -> None:
    env = gymnasium.make(env_id, config=config)
    env.reset(seed=1)
    ends = [env.step(env.action_space.sample())[3] for _ in range(2)]
    assert ends == [False, True]
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(env.action_space.sample())
    env.reset(seed=1)  # a new episode steps again, from its start
    assert env.step(env.action_space.sample())[3] is False
