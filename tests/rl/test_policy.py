"""The NumPy policy: equal to SB3's torch policy, round trip through files, no torch needed."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

from grdf.errors import ConfigError
from grdf.rl.policy import Dense, NumpyPolicy, load_policy, save_policy

torch = pytest.importorskip("torch")
sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.running_mean_std import RunningMeanStd  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

from grdf.rl.export import export_sb3_policy, numpy_policy  # noqa: E402

OBS = spaces.Box(-1.0, 1.0, (9, 10), np.float32)
ACTION_SPACES = {
    "discrete": spaces.Discrete(4),
    "multi_discrete": spaces.MultiDiscrete([3, 3, 3]),
    "box": spaces.Box(-1.0, 1.0, (3, 2), np.float32),
}


class _Spaces(gymnasium.Env):
    """An env that only has spaces (the policies are compared on random observations)."""

    def __init__(self, action_space: spaces.Space) -> None:
        self.observation_space, self.action_space = OBS, action_space
        self.observation_space.seed(0)  # reset/step draw from it: the same draws every run

    def reset(self, *, seed: int | None = None, options: dict | None = None):  # type: ignore[override]
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):  # type: ignore[override]
        return self.observation_space.sample(), 0.0, False, False, {}


def _model(action_space: spaces.Space, activation: type = torch.nn.Tanh, env=None):
    model = sb3.PPO("MlpPolicy", env or _Spaces(action_space), seed=0, device="cpu",
                    policy_kwargs={"net_arch": {"pi": [256, 256], "vf": [256, 256]},
                                   "activation_fn": activation})
    with torch.no_grad():  # move off the orthogonal init so actions vary with the input
        gen = torch.Generator().manual_seed(1)
        for p in model.policy.parameters():
            p.add_(0.1 * torch.randn(p.shape, generator=gen))
    return model


def _observations(n: int = 1000) -> np.ndarray:
    return np.random.default_rng(2).uniform(-1.0, 1.0, (n, *OBS.shape)).astype(np.float32)


def _torch_values(model, obs: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return model.policy.predict_values(torch.as_tensor(obs)).numpy()[:, 0]


@pytest.mark.parametrize("kind", list(ACTION_SPACES))
@pytest.mark.parametrize("activation", [torch.nn.Tanh, torch.nn.ReLU])
def test_numpy_policy_equals_the_torch_policy_on_1000_observations(
        kind: str, activation: type) -> None:
    model = _model(ACTION_SPACES[kind], activation)
    obs = _observations()
    want, _ = model.predict(obs, deterministic=True)
    pol = numpy_policy(model)
    got = pol.predict(obs)
    assert got.shape == want.shape
    if kind == "box":
        assert np.ptp(want) > 0.5  # the means vary, some clipped at the bounds
        np.testing.assert_allclose(got, want, atol=1e-5)
    else:
        assert len(np.unique(want)) > 1
        np.testing.assert_array_equal(got, want)
    np.testing.assert_allclose(pol.value(obs), _torch_values(model, obs), atol=1e-5)
    # one observation gives one action
    single, _ = model.predict(obs[0], deterministic=True)
    np.testing.assert_allclose(pol.predict(obs[0]), single, atol=1e-5)


def test_numpy_policy_applies_vec_normalize_statistics() -> None:
    venv = VecNormalize(DummyVecEnv([lambda: _Spaces(ACTION_SPACES["discrete"])]))
    rng = np.random.default_rng(3)
    rms = venv.obs_rms
    assert isinstance(rms, RunningMeanStd)  # a Box observation: one set of statistics
    rms.mean = rng.normal(0.0, 0.5, OBS.shape)
    rms.var = rng.uniform(0.01, 2.0, OBS.shape)
    model = _model(ACTION_SPACES["discrete"], env=venv)
    obs = _observations()
    want, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(numpy_policy(model, venv).predict(obs), want)
    assert not np.array_equal(numpy_policy(model).predict(obs), want)


def test_policy_files_round_trip_with_their_metadata(tmp_path: Path) -> None:
    model = _model(ACTION_SPACES["multi_discrete"])
    meta = {"observation_layout": {"rows": ["a"]}, "training": {"command": "grdf train"}}
    npz, js = export_sb3_policy(model, tmp_path / "p", metadata=meta)
    assert npz.stat().st_size < 2_000_000
    doc = json.loads(js.read_text())
    assert doc["training"]["command"] == "grdf train" and doc["activation"] == "tanh"
    again = load_policy(tmp_path / "p.json")
    obs = _observations(50)
    np.testing.assert_array_equal(again.predict(obs), numpy_policy(model).predict(obs))
    assert again.metadata["observation_layout"] == {"rows": ["a"]}


def test_bad_policy_input(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="policy"):
        load_policy(tmp_path / "missing")
    layer = Dense(np.zeros((3, 90)), np.zeros(3))
    pol = NumpyPolicy((), layer, (), Dense(np.zeros((1, 90)), np.zeros(1)), "tanh",
                      {"kind": "discrete", "n": 3}, (9, 10))
    with pytest.raises(ConfigError, match="obs"):
        pol.predict(np.zeros((4, 5)))
    with pytest.raises(ConfigError, match="activation"):
        NumpyPolicy((), layer, (), layer, "gelu", {"kind": "discrete"}, (9, 10))
    (tmp_path / "x.json").write_text(json.dumps({"format": "other"}))
    np.savez(tmp_path / "x.npz", a=np.zeros(1))
    with pytest.raises(ConfigError, match="grdf-policy"):
        load_policy(tmp_path / "x")
    save_policy(pol, tmp_path / "ok")
    assert load_policy(tmp_path / "ok.npz").predict(np.zeros((9, 10))) == 0


DRIVE_WITHOUT_TORCH = textwrap.dedent("""
    import json, sys
    from grdf.rl.policy import load_policy
    from grdf.rl.evaluation import run_episodes
    from grdf.rl import ENV_ID, PlatoonEnvConfig
    policy = load_policy(sys.argv[1])
    out = run_episodes(policy.predict, ENV_ID, {"config": PlatoonEnvConfig(duration=3.0)}, [4])
    assert "torch" not in sys.modules and "stable_baselines3" not in sys.modules
    print(json.dumps(out[0]._asdict()))
""")


def test_an_exported_policy_drives_an_episode_without_torch_as_the_torch_policy_does(
        tmp_path: Path, without_torch: str) -> None:
    from grdf.rl import ENV_ID, PlatoonEnv, PlatoonEnvConfig
    from grdf.rl.evaluation import run_episodes

    env = PlatoonEnv(PlatoonEnvConfig(duration=3.0))
    model = _model(env.action_space, env=env)
    export_sb3_policy(model, tmp_path / "policy", metadata={})
    # in this process: the torch policy itself drives the same episode
    want = run_episodes(lambda o: model.predict(o, deterministic=True)[0], ENV_ID,
                        {"config": PlatoonEnvConfig(duration=3.0)}, [4])[0]
    proc = subprocess.run([sys.executable, "-c", without_torch + DRIVE_WITHOUT_TORCH,
                           str(tmp_path / "policy")], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got == pytest.approx(want._asdict())
