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
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grdf.errors import ConfigError, InputError, one_line
from grdf.run_files import replacing, write_text_replacing

FORMAT = "grdf-policy"
VERSION = 1
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "tanh": np.tanh,
    "relu": lambda x: np.maximum(x, 0.0),
    "identity": lambda x: x,
}
ACTION_KINDS = ("discrete", "multi_discrete", "box")
REQUIRED = ("activation", "action_space", "observation_shape", "normalisation")  # JSON keys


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
        """``obs`` as a flat float64 batch, and whether it was a single observation;
        :class:`ConfigError` unless it is one or a non-empty batch of finite numbers."""
        try:
            x = np.asarray(obs, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError("obs", f"{type(obs).__name__} of non-numbers",
                              f"finite numbers of shape {self.observation_shape}") from None
        single = x.shape == self.observation_shape
        if not single and (x.shape[1:] != self.observation_shape or x.shape[0] < 1):
            raise ConfigError("obs", f"shape {x.shape}",
                              f"{self.observation_shape} or (batch >= 1, *{self.observation_shape})")
        if not np.isfinite(x).all():
            raise ConfigError("obs", "non-finite values (NaN or inf)", "finite numbers")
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
    with replacing(npz) as tmp:
        np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]
    doc = {**policy.metadata, "format": FORMAT, "version": VERSION,
           "activation": policy.activation, "action_space": dict(policy.action_space),
           "observation_shape": list(policy.observation_shape), "normalisation": norm}
    write_text_replacing(meta, json.dumps(doc, indent=2, default=_json_default) + "\n")
    return npz, meta


def _read_doc(meta: Path) -> dict[str, Any]:
    """The policy's JSON, checked for its format and the keys :func:`load_policy` reads."""
    try:
        doc = json.loads(meta.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError("policy", f"{meta} is not a readable policy JSON ({one_line(exc)}); "
                         "write it again with grdf train") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise InputError("policy", f"{meta} is not a {FORMAT} file of version {VERSION}")
    missing = [k for k in REQUIRED if k not in doc]
    if missing:
        raise InputError("policy", f"{meta} lacks {', '.join(missing)}; write it again with grdf train")
    return doc


def _read_arrays(npz: Path) -> dict[str, np.ndarray]:
    """The policy's weights (no pickled objects)."""
    try:
        with np.load(npz, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, AttributeError, TypeError) as exc:
        raise InputError("policy", f"{npz} is not a NumPy .npz archive of weights "
                         f"({type(exc).__name__}); write it again with grdf train") from None


def _action_size(space: Mapping[str, Any]) -> int:
    """Outputs of the action head for ``space`` (ValueError/TypeError/KeyError if malformed)."""
    if space["kind"] == "discrete":
        n = space["n"]
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise ValueError(f"action_space.n={n!r} is not a positive integer")
        return n
    if space["kind"] == "multi_discrete":
        nvec = [int(v) for v in space["nvec"]]
        if not nvec or min(nvec) < 1:
            raise ValueError(f"action_space.nvec={space['nvec']!r} is not positive integers")
        return sum(nvec)
    shape = tuple(int(v) for v in space["shape"])
    np.broadcast_to(np.asarray(space["low"], dtype=float), shape)
    np.broadcast_to(np.asarray(space["high"], dtype=float), shape)
    return int(np.prod(shape))


def structure_problem(policy: NumpyPolicy) -> str | None:
    """What does not fit in ``policy`` (layer shapes against each other, the observation
    shape and the action space; finite weights), or None when it is consistent."""
    if not policy.observation_shape or min(policy.observation_shape) < 1:
        return f"observation_shape {list(policy.observation_shape)} is not positive integers"
    try:
        n_out = _action_size(policy.action_space)
    except (KeyError, TypeError, ValueError) as exc:
        return f"its action_space {dict(policy.action_space)} is malformed ({one_line(exc)})"
    n_in = int(np.prod(policy.observation_shape))
    for name, layers, out in (("actor", (*policy.actor, policy.action_head), n_out),
                              ("critic", (*policy.critic, policy.value_head), 1)):
        width = n_in
        for k, layer in enumerate(layers):
            w, b = np.asarray(layer.weight), np.asarray(layer.bias)
            if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
                return (f"{name} layer {k} has weight {w.shape} and bias {b.shape}, "
                        f"after {width} inputs (observation_shape {list(policy.observation_shape)})")
            if w.dtype.kind != "f" or not (np.isfinite(w).all() and np.isfinite(b).all()):
                return f"{name} layer {k} has weights that are not finite numbers"
            width = w.shape[0]
        if width != out:
            return f"the {name}'s head gives {width} outputs, its space needs {out}"
    norm = policy.normalisation
    if norm is not None and (np.shape(norm.mean) != policy.observation_shape
                             or np.shape(norm.var) != policy.observation_shape):
        return f"obs_mean/obs_var are not of observation_shape {list(policy.observation_shape)}"
    return None


def load_policy(path: str | Path) -> NumpyPolicy:
    """Read a policy written by :func:`save_policy` (give either file or the stem); an
    unreadable or inconsistent pair of files raises :class:`InputError` naming the file."""
    npz, meta = policy_paths(path)
    for p in (npz, meta):
        if not p.is_file():
            raise ConfigError("policy", str(p), "an existing policy file (.npz + .json)")
    doc = _read_doc(meta)
    arrays = _read_arrays(npz)
    try:
        policy = _build(doc, arrays)
    except (KeyError, IndexError, TypeError, ValueError) as exc:  # ConfigError is a ValueError
        raise InputError("policy", f"{npz.with_suffix('')} (.npz + .json) is not a usable policy: "
                         f"{one_line(exc)}") from None
    problem = structure_problem(policy)
    if problem is not None:
        raise InputError("policy", f"{npz.with_suffix('')} (.npz + .json) does not fit together: "
                         f"{problem}")
    return policy


def _head(arrays: Mapping[str, np.ndarray], prefix: str) -> Dense:
    """The one layer ``prefix/0`` of an npz; ValueError naming it when it is missing."""
    layers = _layers(arrays, prefix)
    if not layers:
        raise ValueError(f"the .npz has no {prefix}/0/weight")
    return layers[0]


def _build(doc: dict[str, Any], arrays: Mapping[str, np.ndarray]) -> NumpyPolicy:
    """The policy of a checked JSON document and its weights (KeyError etc. if malformed)."""
    norm = doc.pop("normalisation")
    normalisation = None if norm is None else ObsNormalisation(
        arrays["obs_mean"], arrays["obs_var"], float(norm["clip"]), float(norm["epsilon"]))
    known = ("format", "version", "activation", "action_space", "observation_shape")
    if not isinstance(doc["action_space"], dict):
        raise TypeError(f"action_space {doc['action_space']!r} is not a mapping")
    return NumpyPolicy(
        actor=_layers(arrays, "actor"), action_head=_head(arrays, "action_head"),
        critic=_layers(arrays, "critic"), value_head=_head(arrays, "value_head"),
        activation=doc["activation"], action_space=doc["action_space"],
        observation_shape=tuple(int(v) for v in doc["observation_shape"]),
        normalisation=normalisation, metadata={k: v for k, v in doc.items() if k not in known})


def _json_default(value: Any) -> Any:
    """JSON for NumPy scalars and arrays in the metadata."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
