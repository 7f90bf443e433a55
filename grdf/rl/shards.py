"""Batched envs in stable-baselines3's step convention, replayable, and their worker process.

A training run steps K envs.  They live in *blocks*: each block is one Gymnasium vector
env of a registered id (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``,
for grdf one :class:`~grdf.rl.vector.PlatoonVectorEnv` over one ``SimulatorBatch``) with
``SAME_STEP`` autoreset.  An :class:`EnvShard` steps the blocks of one process as one
batch and answers in stable-baselines3's ``VecEnv`` convention: ``(obs, rewards, dones,
infos)`` with one info dict per env, ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]`` at an episode's end, and ``info["episode"]`` (return,
length, time) as SB3's ``Monitor`` writes it.  :func:`shard_worker` runs a shard in a
subprocess; :class:`grdf.rl.sb3_vec.ShardedVecEnv` puts shards together.

Checkpoints do not pickle simulators.  A shard remembers, per env, the generator state
its current episode started from and the actions taken since (at most one episode);
:meth:`EnvShard.set_state` starts fresh envs from those states and takes the actions
again, which gives the same state bit for bit (the vector env's replay contract, see
:mod:`grdf.rl.vector`), and checks the result against the observation it had.

This module imports neither torch nor stable-baselines3, so worker processes stay light.
"""

from __future__ import annotations

import signal
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any, NamedTuple

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from grdf.errors import ConfigError


@dataclass(frozen=True)
class EnvBlock:
    """``num_envs`` envs of the registered ``env_id`` made with ``kwargs``, as one vector env."""

    env_id: str
    num_envs: int  # [-] envs in this block
    kwargs: Mapping[str, Any] = field(default_factory=dict)  # the env's constructor arguments

    def __post_init__(self) -> None:
        if not isinstance(self.num_envs, (int, np.integer)) or self.num_envs < 1:
            raise ConfigError("num_envs", self.num_envs, "an integer >= 1")

    def make(self) -> VectorEnv:
        """The block's vector env, resetting episodes in the step that ends them."""
        try:
            venv = gymnasium.make_vec(self.env_id, num_envs=int(self.num_envs),
                                      vectorization_mode="vector_entry_point",
                                      autoreset_mode=AutoresetMode.SAME_STEP, **self.kwargs)
        except gymnasium.error.Error as exc:
            raise ConfigError("env_id", self.env_id,
                              f"a registered id with a vector entry point ({exc})") from None
        if venv.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
            raise ConfigError("env_id", self.env_id, "a vector env with SAME_STEP autoreset")
        return venv


def split_blocks(blocks: Sequence[EnvBlock], parts: int) -> list[list[EnvBlock]]:
    """Cut the envs of ``blocks`` (in order) into ``parts`` contiguous shards of near-equal
    size; a block cut at a shard border becomes two smaller blocks."""
    total = sum(int(b.num_envs) for b in blocks)
    if not isinstance(parts, (int, np.integer)) or not 1 <= parts <= total:
        raise ConfigError("workers", parts, f"an integer in [1, {total}] (at most one per env)")
    borders = [total * k // parts for k in range(parts + 1)]
    shards: list[list[EnvBlock]] = [[] for _ in range(parts)]
    start = 0
    for block in blocks:
        stop = start + int(block.num_envs)
        for k in range(parts):
            lo, hi = max(start, borders[k]), min(stop, borders[k + 1])
            if hi > lo:
                shards[k].append(EnvBlock(block.env_id, hi - lo, block.kwargs))
        start = stop
    return shards


class EnvRecord(NamedTuple):
    """What it takes to rebuild one env: its episode's start, the actions since, and the
    monitor's counters."""

    start_state: dict[str, Any]  # the env generator's bit_generator.state at episode start
    actions: list[np.ndarray]  # actions taken since the episode started
    episode_return: float  # [-] undiscounted reward so far
    episode_length: int  # [-] steps so far
    last_obs: np.ndarray  # the observation the env last returned (checked on replay)


class StepResult(NamedTuple):
    """One step of a shard in SB3's convention."""

    obs: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    infos: list[dict[str, Any]]


def unbatch_info(info: Mapping[str, Any], b: int) -> dict[str, Any]:
    """Env ``b``'s entries of a Gymnasium vector info dict (each key an array over envs
    with a ``_key`` mask), as a plain dict."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info.get(f"_{key}")
        if mask is not None and not mask[b]:
            continue
        out[key] = unbatch_info(value, b) if isinstance(value, Mapping) else value[b]
    return out


class EnvShard:
    """The blocks of one process stepped as one batch (see the module doc)."""

    def __init__(self, blocks: Sequence[EnvBlock]) -> None:
        if not blocks:
            raise ConfigError("blocks", "[]", "at least one block of envs")
        self.venvs = [block.make() for block in blocks]
        self.sizes = [int(v.num_envs) for v in self.venvs]
        self.num_envs = sum(self.sizes)
        first = self.venvs[0]
        self.observation_space: spaces.Space = first.single_observation_space
        self.action_space: spaces.Space = first.single_action_space
        for v in self.venvs[1:]:
            if (v.single_observation_space != self.observation_space
                    or v.single_action_space != self.action_space):
                raise ConfigError("blocks", "envs with different spaces",
                                  "one observation and one action space for all envs")
        n = self.num_envs
        self._actions: list[list[np.ndarray]] = [[] for _ in range(n)]
        self._returns = np.zeros(n)
        self._lengths = np.zeros(n, dtype=np.int64)
        self._obs = np.zeros((n, *(self.observation_space.shape or ())), dtype=np.float32)
        self._t0 = time.time()

    def _slices(self) -> list[slice]:
        edges = np.cumsum([0, *self.sizes]).tolist()
        return [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]

    def reset(self, seeds: Sequence[int | None]) -> np.ndarray:
        """Reset every env, env ``b`` from ``seeds[b]``; the first observations."""
        if len(seeds) != self.num_envs:
            raise ConfigError("seeds", f"{len(seeds)} seeds", f"{self.num_envs}, one per env")
        obs = [v.reset(seed=list(seeds[s]))[0]  # type: ignore[arg-type]  # one per env
               for v, s in zip(self.venvs, self._slices())]
        self._obs = np.concatenate(obs).astype(np.float32, copy=False)
        self._actions = [[] for _ in range(self.num_envs)]
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return self._obs.copy()

    def step(self, actions: np.ndarray) -> StepResult:
        """One step of every env in SB3's convention (see the module doc)."""
        actions = np.asarray(actions)
        obs, rewards, dones, infos = [], [], [], []
        for venv, sl in zip(self.venvs, self._slices()):
            o, r, term, trunc, info = venv.step(actions[sl])
            obs.append(o)
            rewards.append(r)
            dones.append(term | trunc)
            infos.extend(self._env_infos(term, trunc, info))
        self._obs = np.concatenate(obs).astype(np.float32, copy=False)
        for b in range(self.num_envs):
            self._actions[b].append(actions[b].copy())
        res = StepResult(self._obs.copy(), np.concatenate(rewards).astype(np.float32),
                         np.concatenate(dones), infos)
        self._account(res)
        return res

    def _env_infos(self, term: np.ndarray, trunc: np.ndarray,
                   info: Mapping[str, Any]) -> list[dict[str, Any]]:
        """Per-env info dicts of one block's step."""
        out = []
        for j in range(term.size):
            if not (term[j] or trunc[j]):
                out.append(unbatch_info(info, j))
                continue
            env_info = unbatch_info(info["final_info"], j)
            env_info["terminal_observation"] = info["final_obs"][j]
            env_info["TimeLimit.truncated"] = bool(trunc[j] and not term[j])
            out.append(env_info)
        return out

    def _account(self, res: StepResult) -> None:
        """Monitor counters: add this step's rewards; close the episodes that ended (their
        actions are dropped: a replay starts from the new episode)."""
        self._returns += res.rewards
        self._lengths += 1
        for b in np.flatnonzero(res.dones).tolist():
            res.infos[b]["episode"] = {"r": float(self._returns[b]), "l": int(self._lengths[b]),
                                   "t": round(time.time() - self._t0, 6)}
            self._returns[b] = 0.0
            self._lengths[b] = 0
            self._actions[b] = []

    def get_state(self) -> list[EnvRecord]:
        """Per env, what :meth:`set_state` needs to rebuild it."""
        starts = [s for v in self.venvs for s in v.start_states]  # type: ignore[attr-defined]
        return [EnvRecord(starts[b], list(self._actions[b]), float(self._returns[b]),
                          int(self._lengths[b]), self._obs[b].copy())
                for b in range(self.num_envs)]

    def set_state(self, records: Sequence[EnvRecord]) -> np.ndarray:
        """Rebuild every env from ``records`` by replay; the current observations.  Raises
        RuntimeError if a replayed env does not come back to its recorded observation."""
        if len(records) != self.num_envs:
            raise ConfigError("records", f"{len(records)} records", f"{self.num_envs}")
        for venv, sl in zip(self.venvs, self._slices()):
            self._obs[sl] = replay(venv, records[sl])
        for b, rec in enumerate(records):
            if not np.array_equal(self._obs[b], rec.last_obs):
                raise RuntimeError(f"env {b} did not replay to its recorded observation: "
                                   "the env is not deterministic given its seed and actions")
            self._actions[b] = list(rec.actions)
            self._returns[b] = rec.episode_return
            self._lengths[b] = rec.episode_length
        return self._obs.copy()

    def close(self) -> None:
        """Close the vector envs."""
        for v in self.venvs:
            v.close()


def replay(venv: VectorEnv, records: Sequence[EnvRecord]) -> np.ndarray:
    """Bring every env of ``venv`` to the end of its record's actions; the observations.

    Env b needs L_b steps.  All replays end in the same vector step: env b is started
    from its start state (reset mask) after max L - L_b filler steps, whose actions and
    outcome do not matter because the reset replaces that episode.  Every env is reset
    once before the first step, so a filler step never meets an env that was never reset."""
    n = int(venv.num_envs)
    lengths = np.array([len(r.actions) for r in records])
    longest = int(lengths.max(initial=0))
    filler = filler_action(venv.single_action_space)
    states = [r.start_state for r in records]
    obs = np.zeros((n, *(venv.single_observation_space.shape or ())), dtype=np.float32)
    for t in range(longest + 1):
        mask = ((longest - lengths) == t) | (t == 0)
        if mask.any():
            obs = venv.reset(options={"reset_mask": mask, "start_states": states})[0]
        if t == longest:
            break
        acts = np.stack([records[b].actions[t - (longest - lengths[b])]
                         if t >= longest - lengths[b] else filler for b in range(n)])
        obs = venv.step(acts)[0]
    return obs


def filler_action(space: spaces.Space) -> np.ndarray:
    """A valid action of ``space`` that needs no generator (zeros where allowed)."""
    zero = np.zeros(space.shape or (), dtype=space.dtype)
    if space.contains(zero):
        return zero
    if isinstance(space, spaces.Box):
        return np.clip(zero, space.low, space.high).astype(space.dtype)
    raise ConfigError("action_space", space, "a Box, Discrete or MultiDiscrete space")


def shard_worker(conn: Connection, blocks: list[EnvBlock]) -> None:
    """Serve one :class:`EnvShard` over ``conn`` until ``("close", None)`` (or the parent's
    end of the pipe closes). A terminal's Ctrl-C reaches the whole process group: the worker
    ignores it and leaves it to the parent, which then closes the worker in order."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    shard: EnvShard | None = None
    try:
        shard = EnvShard(blocks)
        conn.send(("ok", (shard.observation_space, shard.action_space, shard.num_envs)))
        while True:
            cmd, data = conn.recv()
            if cmd == "close":
                conn.send(("ok", None))
                break
            conn.send(("ok", run_command(shard, cmd, data)))
    except (EOFError, KeyboardInterrupt):
        pass
    except Exception:  # the parent re-raises it with this traceback
        conn.send(("error", traceback.format_exc()))
    finally:
        if shard is not None:
            shard.close()
        conn.close()


def run_command(shard: EnvShard, cmd: str, data: Any) -> Any:
    """One request to a shard: step, reset, get_state, set_state or get_attr."""
    if cmd == "step":
        return shard.step(data)
    if cmd == "reset":
        return shard.reset(data)
    if cmd == "get_state":
        return shard.get_state()
    if cmd == "set_state":
        return shard.set_state(data)
    if cmd == "get_attr":
        return [getattr(v, data) for v, size in zip(shard.venvs, shard.sizes)
                for _ in range(size)]
    raise ValueError(f"unknown shard command {cmd!r}")
