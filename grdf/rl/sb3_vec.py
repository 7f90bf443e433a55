"""stable-baselines3 ``VecEnv`` over batched env shards, in this process and in subprocesses.

``ShardedVecEnv(blocks, workers=W)`` cuts the K envs of ``blocks`` into W contiguous
shards (:func:`grdf.rl.shards.split_blocks`).  Shard 0 runs in this process; shards 1..W-1
run in worker processes (:func:`grdf.rl.shards.shard_worker`, SB3's ``SubprocVecEnv``
pattern over pipes).  A step sends the workers their actions, steps shard 0 meanwhile and
then collects the workers' answers, so with W = 2 both cores simulate while the policy
waits.

Determinism: env b is seeded ``seed + b`` (SB3's ``VecEnv.seed``) whatever the layout, its
episode depends only on its seed and actions, and the policy sees the K observations in
the same order, so one seed gives the same training run for every W (tested).
:meth:`ShardedVecEnv.get_state` / :meth:`ShardedVecEnv.set_state` save and rebuild the
envs by replay (:class:`grdf.rl.shards.EnvRecord`); a state taken with one layout can be
restored into another.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from grdf.rl.shards import EnvBlock, EnvRecord, EnvShard, shard_worker, split_blocks


class RemoteShard:
    """An :class:`EnvShard` in a worker process, driven over a pipe."""

    def __init__(self, blocks: list[EnvBlock], ctx: Any) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=shard_worker, args=(child, blocks), daemon=True)
        self.process.start()
        child.close()
        self.num_envs = sum(int(b.num_envs) for b in blocks)

    def ready(self) -> None:
        """Wait until the worker has made its envs."""
        self.receive()

    def send(self, cmd: str, data: Any = None) -> None:
        """Ask the worker to run ``cmd``."""
        self.conn.send((cmd, data))

    def receive(self) -> Any:
        """The worker's answer; its exception re-raised here."""
        try:
            status, payload = self.conn.recv()
        except (EOFError, ConnectionError):
            raise RuntimeError(f"env worker {self.process.pid} died "
                               f"(exit code {self.process.exitcode})") from None
        if status == "error":
            raise RuntimeError(f"env worker failed:\n{payload}")
        return payload

    def call(self, cmd: str, data: Any = None) -> Any:
        """Send and wait for the answer."""
        self.send(cmd, data)
        return self.receive()

    def close(self) -> None:
        """Stop the worker."""
        if self.process.is_alive():
            try:
                self.call("close")
            except (OSError, EOFError, RuntimeError):  # a worker gone already: just reap it
                pass
        self.process.join(timeout=10)
        if self.process.is_alive():
            self.process.terminate()
        self.conn.close()


class ShardedVecEnv(VecEnv):
    """K batched envs in ``workers`` processes as one SB3 ``VecEnv`` (see the module doc)."""

    def __init__(self, blocks: Sequence[EnvBlock], workers: int = 1,
                 start_method: str | None = None) -> None:
        parts = split_blocks(blocks, workers)
        method = start_method or ("forkserver" if "forkserver" in mp.get_all_start_methods()
                                  else "spawn")
        ctx = mp.get_context(method)
        self.remotes: list[RemoteShard] = []
        try:
            self.remotes = [RemoteShard(p, ctx) for p in parts[1:]]
            self.local = EnvShard(parts[0])  # made while the workers make theirs
            for r in self.remotes:
                r.ready()
        except BaseException:
            for r in self.remotes:
                r.close()
            raise
        self.sizes = [self.local.num_envs] + [r.num_envs for r in self.remotes]
        self.workers = len(self.sizes)
        self._closed = False
        self._actions: np.ndarray | None = None
        super().__init__(sum(self.sizes), self.local.observation_space, self.local.action_space)

    def _slices(self) -> list[slice]:
        edges = np.cumsum([0, *self.sizes]).tolist()
        return [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]

    # ------------------------------------------------------------- VecEnv API
    def reset(self) -> VecEnvObs:
        """Reset every env with the seeds given to :meth:`seed` (then forgotten)."""
        sl = self._slices()
        for r, s in zip(self.remotes, sl[1:]):
            r.send("reset", self._seeds[s])
        obs = [self.local.reset(self._seeds[sl[0]])] + [r.receive() for r in self.remotes]
        self._reset_seeds()
        self._reset_options()
        return np.concatenate(obs)

    def step_async(self, actions: np.ndarray) -> None:
        """Hand the workers their actions (the local shard steps in :meth:`step_wait`)."""
        sl = self._slices()
        for r, s in zip(self.remotes, sl[1:]):
            r.send("step", actions[s])
        self._actions = actions[sl[0]]

    def step_wait(self) -> VecEnvStepReturn:
        """Step the local shard, then gather the workers' steps."""
        assert self._actions is not None, "step_async first"
        results = [self.local.step(self._actions)] + [r.receive() for r in self.remotes]
        self._actions = None
        infos = [info for res in results for info in res.infos]
        return (np.concatenate([r.obs for r in results]),
                np.concatenate([r.rewards for r in results]),
                np.concatenate([r.dones for r in results]), infos)

    def close(self) -> None:
        """Stop the workers and close every env."""
        if self._closed:
            return
        self._closed = True
        for r in self.remotes:
            r.close()
        self.local.close()

    # ------------------------------------------------------------- checkpoints
    def get_state(self) -> list[EnvRecord]:
        """Per env (global order), the record that rebuilds it."""
        for r in self.remotes:
            r.send("get_state")
        return self.local.get_state() + [rec for r in self.remotes for rec in r.receive()]

    def set_state(self, records: Sequence[EnvRecord]) -> np.ndarray:
        """Rebuild every env from its record (any earlier layout); the observations."""
        records = list(records)
        sl = self._slices()
        for r, s in zip(self.remotes, sl[1:]):
            r.send("set_state", records[s])
        obs = [self.local.set_state(records[sl[0]])] + [r.receive() for r in self.remotes]
        return np.concatenate(obs)

    # ------------------------------------------------------------- attributes
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of the vector env holding each env (``render_mode`` is None)."""
        if attr_name == "render_mode":
            values: list[Any] = [None] * self.num_envs
        else:
            for r in self.remotes:
                r.send("get_attr", attr_name)
            local = [getattr(v, attr_name) for v, n in zip(self.local.venvs, self.local.sizes)
                     for _ in range(n)]
            values = local + [x for r in self.remotes for x in r.receive()]
        return [values[i] for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Not supported: the envs are configured when they are made."""
        raise AttributeError("ShardedVecEnv envs are configured at construction")

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """Not supported: the envs are stepped only through the VecEnv API."""
        raise AttributeError("ShardedVecEnv has no per-env methods")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """No env is wrapped (the shard writes SB3's monitor info itself)."""
        return [False for _ in self._get_indices(indices)]
