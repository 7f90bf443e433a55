"""PlatoonEnv: the Gymnasium API, determinism, observation and reward numbers, actions."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from grdf.errors import ConfigError
from grdf.rl import ENV_ID, FEATURES, PlatoonEnv, PlatoonEnvConfig
from grdf.rl.env import LEFT, lane_targets, references_for
from grdf.rl.observation import Kinematics, ObservationParams, observe, observed_others
from grdf.rl.reward import RewardParams, platoon_reward
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator

COL = {name: k for k, name in enumerate(FEATURES)}


@pytest.mark.parametrize("action_type", ["lanes", "continuous"])
def test_gymnasium_env_checker_passes(action_type: str) -> None:
    env = gymnasium.make(ENV_ID, config=PlatoonEnvConfig(action_type=action_type, duration=4.0),
                         render_mode="rgb_array")
    check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3


@pytest.mark.parametrize("code", [
    "import grdf, gymnasium; gymnasium.make('grdf/PlatoonReorg-v0').reset(seed=0)",
    "import gymnasium; gymnasium.make('grdf:grdf/Platoon-v0').reset(seed=0)",
])
def test_importing_grdf_alone_registers_the_envs(code: str) -> None:
    """As ``import highway_env`` does: a fresh interpreter, no ``import grdf.rl``."""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-500:]


def _rollout(seed: int, steps: int = 12) -> tuple[list[np.ndarray], list[float]]:
    env = PlatoonEnv(PlatoonEnvConfig(action_type="continuous", duration=6.0,
                                      observation=ObservationParams(position_noise=0.5,
                                                                    speed_noise=0.2)))
    obs, _ = env.reset(seed=seed)
    act = np.tile([[0.1, 0.0]], (env.sim.config.platoon.size, 1)).astype(np.float32)
    seen, rewards = [obs], []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(act)
        seen.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return seen, rewards


def test_one_seed_fixes_the_episode_with_noise() -> None:
    a_obs, a_r = _rollout(3)
    b_obs, b_r = _rollout(3)
    c_obs, _ = _rollout(4)
    assert a_r == b_r
    for a, b in zip(a_obs, b_obs):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a_obs[0], c_obs[0])


def test_observation_rows_match_their_definition() -> None:
    sim = Simulator(scenario_config("cut-in"))
    inp = sim.reset(0)
    p = ObservationParams(k_nearest=5)
    obs = observe(inp, Kinematics(inp), p, np.random.default_rng(0))
    pl = inp.platoon
    assert obs.shape == (pl.size + 5, len(FEATURES))
    assert obs.dtype == np.float32 and np.all(np.abs(obs) <= 1.0)
    # Leader: absolute; x = 0, vx = 25 m/s / 40 m/s; the members 10 and 20 m behind it.
    assert obs[0, COL["x"]] == 0.0 and obs[0, COL["vx"]] == pytest.approx(25.0 / 40.0)
    assert obs[1, COL["x"]] == pytest.approx(-0.1) and obs[2, COL["x"]] == pytest.approx(-0.2)
    assert obs[1, COL["vx"]] == pytest.approx(0.0) and obs[1, COL["y"]] == pytest.approx(0.0)
    # The others: the five nearest to the leader, nearest first, as by brute force.
    lead = pl[0]
    others = [i for i in np.flatnonzero(inp.active) if i not in pl]
    d = {i: np.hypot(inp.x[i] - inp.x[lead], inp.y[i] - inp.y[lead]) for i in others}
    want = sorted((i for i in others if d[i] <= p.perception_range), key=lambda i: d[i])[:5]
    got = observed_others(inp, 5, p.perception_range)
    assert list(got) == want
    rows = obs[pl.size:]
    np.testing.assert_allclose(rows[:, COL["x"]], (inp.x[want] - inp.x[lead]) / 100.0,
                               atol=1e-6)
    assert np.all(rows[:, COL["presence"]] == 1.0)


def test_finite_differences_give_acceleration_and_jerk() -> None:
    sim = Simulator(scenario_config("free"))
    inp = sim.reset(1)
    kin = Kinematics(inp)
    lead = inp.platoon[0]
    for _ in range(3):  # the leader accelerates at 1 m/s^2 on a straight lane
        sim.step(np.ones(inp.platoon.size), np.zeros(inp.platoon.size))
        inp = sim.control_input()
        kin.update(inp)
    assert kin.acc[lead, 0] == pytest.approx(1.0, abs=1e-9)
    assert kin.jerk[lead, 0] == pytest.approx(0.0, abs=1e-6)
    # A reused slot (new vehicle id) starts from zero.
    assert inp.vid is not None
    vid = inp.vid.copy()
    vid[lead] += 1000
    kin.update(dataclasses.replace(inp, vid=vid))
    assert kin.acc[lead, 0] == 0.0


def test_reward_terms_on_a_perfect_formation_and_on_a_crash() -> None:
    sim = Simulator(scenario_config("free"))
    inp = sim.reset(2)
    p = RewardParams()
    ok = platoon_reward(inp, False, p)
    assert ok.discipline == 0.0  # 10 m apart, one lane, equal speeds
    assert ok.efficiency == pytest.approx(25.0 / 40.0)
    assert 0.0 <= ok.risk <= 1.0 and ok.safety == pytest.approx(-p.w_risk * ok.risk)
    crash = platoon_reward(inp, True, p)
    assert crash.safety == pytest.approx(ok.safety - 1.0)
    assert crash.total == pytest.approx(ok.total - p.w_safety)


def test_lane_actions_move_the_platoon_left_through_the_execution_layer() -> None:
    # free traffic, seed 4: lane 0 has room next to the platoon (lane 1).
    env = PlatoonEnv(PlatoonEnvConfig(scenario="free", duration=12.0))
    env.reset(seed=4)
    n = env.sim.config.platoon.size
    obs, _, term, _, info = env.step(np.full(n, LEFT))
    assert list(info["target_lanes"]) == [0] * n
    for _ in range(45):  # 9 s of "keep"
        obs, _, term, trunc, info = env.step(np.zeros(n, dtype=np.int64))
        assert not term
    y = env.sim.v.y[env.sim.platoon]
    np.testing.assert_allclose(y, 0.0, atol=0.3)
    assert np.all(np.asarray(info["target_lanes"]) == 0)


def test_full_throttle_into_a_hard_brake_terminates_with_the_crash_penalty() -> None:
    env = PlatoonEnv(PlatoonEnvConfig(scenario="hard-brake", action_type="continuous"))
    env.reset(seed=0)
    n = env.sim.config.platoon.size
    full = np.tile([[1.0, 0.0]], (n, 1)).astype(np.float32)
    for _ in range(200):
        _, r, term, trunc, info = env.step(full)
        if term or trunc:
            break
    assert term and not trunc and info["platoon_crashed"]
    assert info["reward_terms"]["safety"] <= -1.0


def test_helpers_and_bad_config() -> None:
    lane, target = np.array([1, 1, 2]), np.array([1, 2, 2])
    # member 1 is mid-change (keeps its target); 0 goes left; 2 cannot go right off the road
    np.testing.assert_array_equal(lane_targets(np.array([1, 1, 2]), lane, target, 3), [0, 2, 2])
    np.testing.assert_array_equal(references_for(np.array([1, 0, 1]), np.array([7, 8, 9])),
                                  [-1, -1, 7])
    with pytest.raises(ConfigError, match="action_type"):
        PlatoonEnvConfig(action_type="steer")
    with pytest.raises(ConfigError, match="scenario"):
        PlatoonEnvConfig(scenario="rain")
    with pytest.raises(ConfigError, match="decision_period"):
        PlatoonEnvConfig(decision_period=0)


@pytest.mark.parametrize("action_type", ["lanes", "continuous"])
def test_stable_baselines3s_env_checker_passes(action_type: str,
                                               recwarn: pytest.WarningsRecorder) -> None:
    # SB3's own checker (spaces, dtypes, reset/step API, determinism of reset(seed)); its
    # one remark is the 2-D observation, which SB3's MlpPolicy flattens.
    checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = PlatoonEnv(PlatoonEnvConfig(action_type=action_type, duration=2.0))
    checker.check_env(env, warn=True)
    remarks = {str(w.message).split(".")[0] for w in recwarn}
    assert remarks <= {"Your observation  has an unconventional shape (neither an image, "
                       "nor a 1D vector)"}
