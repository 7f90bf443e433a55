"""A trained actor-critic policy as plain arrays, run in NumPy (no torch needed).

A policy is two files with one stem: ``<stem>.npz`` holds the weights and ``<stem>.json``
what they mean and where they come from: the action and observation spaces, the
observation layout, the env configuration, the training command, the git commit and the
library versions.  :func:`grdf.rl.export.export_sb3_policy` writes them from a
stable-baselines3 PPO model; :func:`load_policy` reads them back here.

The network is SB3's ``ActorCriticPolicy`` with an MLP: the observation is flattened
(after the running normalisation of ``VecNormalize``, when training used one), then the
actor's hidden layers and the action head give logits (``Discrete``: argmax;
``MultiDiscrete``: argmax of each sub-space's logits) or the Gaussian mean (``Box``:
clipped to the bounds, as SB3's ``predict`` does); the critic's hidden layers and the
value head give V(s).  Deterministic actions only: this is what evaluation runs.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grdf.errors import ConfigError

FORMAT = "grdf-policy"
VERSION = 1
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "tanh": np.tanh,
    "relu": lambda x: np.maximum(x, 0.0),
    "identity": lambda x: x,
}
ACTION_KINDS = ("discrete", "multi_discrete", "box")


@dataclass(frozen=True)
class Dense:
    """One fully connected layer, ``y = x @ weight.T + bias`` (torch's layout)."""

    weight: np.ndarray  # (out, in)
    bias: np.ndarray  # (out,)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Apply the layer to a batch ``x`` of shape (batch, in)."""
        return x @ self.weight.T + self.bias


@dataclass(frozen=True)
class ObsNormalisation:
    """VecNormalize's observation transform: clip((obs - mean) / sqrt(var + eps))."""

    mean: np.ndarray
    var: np.ndarray
    clip: float = 10.0  # [-] VecNormalize's clip_obs
    epsilon: float = 1e-8  # [-] VecNormalize's epsilon

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Normalise a batch of observations."""
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon),
                       -self.clip, self.clip)


@dataclass(frozen=True)
class NumpyPolicy:
    """An SB3 MLP actor-critic in NumPy (see the module doc)."""

    actor: tuple[Dense, ...]  # hidden layers of the actor
    action_head: Dense
    critic: tuple[Dense, ...]  # hidden layers of the critic
    value_head: Dense
    activation: str  # one of ACTIVATIONS
    action_space: Mapping[str, Any]  # {"kind": ..., "n" | "nvec" | "shape", "low", "high"}
    observation_shape: tuple[int, ...]
    normalisation: ObsNormalisation | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)  # the JSON's other entries

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise ConfigError("activation", self.activation, f"one of {', '.join(ACTIVATIONS)}")
        if self.action_space.get("kind") not in ACTION_KINDS:
            raise ConfigError("action_space.kind", self.action_space.get("kind"),
                              f"one of {', '.join(ACTION_KINDS)}")

    def _batch(self, obs: np.ndarray) -> tuple[np.ndarray, bool]:
        """``obs`` as a flat float64 batch, and whether it was a single observation."""
        x = np.asarray(obs, dtype=np.float64)
        single = x.shape == self.observation_shape
        if not single and x.shape[1:] != self.observation_shape:
            raise ConfigError("obs", f"shape {x.shape}",
                              f"{self.observation_shape} or (batch, *{self.observation_shape})")
        x = x.reshape(1 if single else x.shape[0], -1)
        if self.normalisation is not None:
            x = self.normalisation(x.reshape(-1, *self.observation_shape)).reshape(x.shape[0], -1)
        return x, single

    def _hidden(self, layers: tuple[Dense, ...], x: np.ndarray) -> np.ndarray:
        act = ACTIVATIONS[self.activation]
        for layer in layers:
            x = act(layer(x))
        return x

    def action_outputs(self, obs: np.ndarray) -> np.ndarray:
        """The action head's output of a batch: logits, or the Gaussian mean."""
        x, _ = self._batch(obs)
        return self.action_head(self._hidden(self.actor, x))

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action of one observation or of a batch."""
        x, single = self._batch(obs)
        out = self.action_head(self._hidden(self.actor, x))
        space = self.action_space
        if space["kind"] == "discrete":
            act = np.argmax(out, axis=1)
        elif space["kind"] == "multi_discrete":
            edges = np.cumsum(space["nvec"])[:-1]
            act = np.stack([np.argmax(part, axis=1) for part in np.split(out, edges, axis=1)], 1)
        else:
            shape = tuple(space["shape"])
            low, high = np.asarray(space["low"]), np.asarray(space["high"])
            act = np.clip(out.reshape(-1, *shape), low, high).astype(np.float32)
        return act[0] if single else act

    def value(self, obs: np.ndarray) -> np.ndarray | float:
        """The critic's V(s) of one observation (a float) or of a batch."""
        x, single = self._batch(obs)
        v = self.value_head(self._hidden(self.critic, x))[:, 0]
        return float(v[0]) if single else v


def _layers(arrays: Mapping[str, np.ndarray], prefix: str) -> tuple[Dense, ...]:
    """The layers ``prefix/0``, ``prefix/1``, ... of an npz."""
    out: list[Dense] = []
    while f"{prefix}/{len(out)}/weight" in arrays:
        k = f"{prefix}/{len(out)}"
        out.append(Dense(arrays[f"{k}/weight"], arrays[f"{k}/bias"]))
    return tuple(out)


def policy_paths(path: str | Path) -> tuple[Path, Path]:
    """The ``.npz`` and ``.json`` of a policy, from either of them or their stem."""
    p = Path(path)
    stem = p.with_suffix("") if p.suffix in (".npz", ".json") else p
    return stem.with_suffix(".npz"), stem.with_suffix(".json")


def save_policy(policy: NumpyPolicy, path: str | Path) -> tuple[Path, Path]:
    """Write ``policy`` as ``<stem>.npz`` + ``<stem>.json``; the two paths."""
    npz, meta = policy_paths(path)
    npz.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    for prefix, layers in (("actor", policy.actor), ("critic", policy.critic),
                           ("action_head", (policy.action_head,)),
                           ("value_head", (policy.value_head,))):
        for k, layer in enumerate(layers):
            arrays[f"{prefix}/{k}/weight"] = layer.weight
            arrays[f"{prefix}/{k}/bias"] = layer.bias
    norm = None
    if policy.normalisation is not None:
        arrays["obs_mean"] = policy.normalisation.mean
        arrays["obs_var"] = policy.normalisation.var
        norm = {"clip": policy.normalisation.clip, "epsilon": policy.normalisation.epsilon}
    np.savez_compressed(npz, **arrays)  # type: ignore[arg-type]
    doc = {**policy.metadata, "format": FORMAT, "version": VERSION,
           "activation": policy.activation, "action_space": dict(policy.action_space),
           "observation_shape": list(policy.observation_shape), "normalisation": norm}
    meta.write_text(json.dumps(doc, indent=2, default=_json_default) + "\n")
    return npz, meta


def load_policy(path: str | Path) -> NumpyPolicy:
    """Read a policy written by :func:`save_policy` (give either file or the stem)."""
    npz, meta = policy_paths(path)
    for p in (npz, meta):
        if not p.is_file():
            raise ConfigError("policy", str(p), "an existing policy file (.npz + .json)")
    doc = json.loads(meta.read_text())
    if doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise ConfigError("policy", str(meta), f"a {FORMAT} file of version {VERSION}")
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    norm = doc.pop("normalisation")
    normalisation = None if norm is None else ObsNormalisation(
        arrays["obs_mean"], arrays["obs_var"], float(norm["clip"]), float(norm["epsilon"]))
    known = ("format", "version", "activation", "action_space", "observation_shape")
    return NumpyPolicy(
        actor=_layers(arrays, "actor"), action_head=_layers(arrays, "action_head")[0],
        critic=_layers(arrays, "critic"), value_head=_layers(arrays, "value_head")[0],
        activation=doc["activation"], action_space=doc["action_space"],
        observation_shape=tuple(doc["observation_shape"]), normalisation=normalisation,
        metadata={k: v for k, v in doc.items() if k not in known})


def _json_default(value: Any) -> Any:
    """JSON for NumPy scalars and arrays in the metadata."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
