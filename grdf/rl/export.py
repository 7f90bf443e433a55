"""Export a stable-baselines3 PPO policy to the NumPy policy files of :mod:`grdf.rl.policy`.

Needs torch and stable-baselines3 (the ``train`` extra); running the exported policy
does not.
"""

from __future__ import annotations

import platform
import subprocess
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from grdf.errors import ConfigError
from grdf.rl.policy import Dense, NumpyPolicy, ObsNormalisation, save_policy

ACTIVATION_NAMES = {"Tanh": "tanh", "ReLU": "relu", "Identity": "identity"}


def _dense_layers(module: Any) -> tuple[Dense, ...]:
    """The Linear layers of a torch Sequential, as arrays (activations checked apart)."""
    import torch

    out = []
    for layer in module:
        if isinstance(layer, torch.nn.Linear):
            out.append(_dense(layer))
    return tuple(out)


def _dense(layer: Any) -> Dense:
    return Dense(layer.weight.detach().cpu().numpy().copy(),
                 layer.bias.detach().cpu().numpy().copy())


def action_space_doc(space: spaces.Space) -> dict[str, Any]:
    """The JSON description of an action space the NumPy policy can run."""
    if isinstance(space, spaces.Discrete):
        return {"kind": "discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.MultiDiscrete):
        if space.nvec.ndim != 1:
            raise ConfigError("action_space", space, "a one-dimensional MultiDiscrete")
        return {"kind": "multi_discrete", "nvec": [int(n) for n in space.nvec]}
    if isinstance(space, spaces.Box):
        return {"kind": "box", "shape": list(space.shape), "low": space.low.tolist(),
                "high": space.high.tolist()}
    raise ConfigError("action_space", type(space).__name__, "Discrete, MultiDiscrete or Box")


def numpy_policy(model: Any, vec_normalize: Any = None,
                 metadata: Mapping[str, Any] | None = None) -> NumpyPolicy:
    """The NumPy twin of ``model.policy`` (an SB3 ``ActorCriticPolicy`` with an MLP)."""
    from stable_baselines3.common.torch_layers import FlattenExtractor

    pol = model.policy
    if not isinstance(pol.features_extractor, FlattenExtractor):
        raise ConfigError("features_extractor", type(pol.features_extractor).__name__,
                          "FlattenExtractor (MlpPolicy)")
    if getattr(pol, "squash_output", False) or getattr(pol, "use_sde", False):
        raise ConfigError("policy", "gSDE / squashed output", "a plain Gaussian or categorical")
    obs_space = model.observation_space
    if not isinstance(obs_space, spaces.Box) or obs_space.dtype == np.uint8:
        raise ConfigError("observation_space", obs_space, "a float Box (no image scaling)")
    act_name = pol.activation_fn.__name__
    if act_name not in ACTIVATION_NAMES:
        raise ConfigError("activation_fn", act_name, f"one of {', '.join(ACTIVATION_NAMES)}")
    a = model.action_space
    space_doc = action_space_doc(a)
    if space_doc["kind"] == "discrete" and space_doc["start"] != 0:
        raise ConfigError("action_space.start", space_doc["start"], "0")
    norm = None
    if vec_normalize is not None and vec_normalize.norm_obs:
        norm = ObsNormalisation(np.asarray(vec_normalize.obs_rms.mean, dtype=np.float64),
                                np.asarray(vec_normalize.obs_rms.var, dtype=np.float64),
                                float(vec_normalize.clip_obs), float(vec_normalize.epsilon))
    mlp = pol.mlp_extractor
    return NumpyPolicy(actor=_dense_layers(mlp.policy_net), action_head=_dense(pol.action_net),
                       critic=_dense_layers(mlp.value_net), value_head=_dense(pol.value_net),
                       activation=ACTIVATION_NAMES[act_name], action_space=space_doc,
                       observation_shape=tuple(obs_space.shape or ()), normalisation=norm,
                       metadata=dict(metadata or {}))


def provenance(command: str) -> dict[str, Any]:
    """Where a policy comes from: the command, the git commit and the library versions."""
    import gymnasium
    import stable_baselines3
    import torch

    root = Path(__file__).resolve().parents[2]
    commit, dirty = "unknown", None
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, check=True, timeout=10).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                cwd=root, capture_output=True, text=True, check=True,
                                timeout=10).stdout
        dirty = bool(status.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    return {"command": command, "git_commit": commit, "git_dirty": dirty,
            "versions": {"stable_baselines3": stable_baselines3.__version__,
                         "torch": torch.__version__, "gymnasium": gymnasium.__version__,
                         "numpy": np.__version__, "python": platform.python_version()}}


def export_sb3_policy(model: Any, path: str | Path, *, metadata: Mapping[str, Any],
                      vec_normalize: Any = None) -> tuple[Path, Path]:
    """Write ``model``'s policy as ``<path>.npz`` + ``<path>.json``; the two paths."""
    return save_policy(numpy_policy(model, vec_normalize, metadata), path)
