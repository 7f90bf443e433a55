"""Many ``PlatoonEnv`` episodes as one Gymnasium ``VectorEnv`` over a ``SimulatorBatch``.

All episodes' simulators share one set of vehicle arrays (:mod:`grdf.sim.batch`), so a
vector step costs about one simulation step of all their vehicles, not one per env.
Autoreset follows Gymnasium's ``NEXT_STEP`` mode: the step after an episode ends resets
it (its action is ignored; reward 0, not terminated).  ``reset(seed=s)`` seeds env ``b``
with ``s + b``, so env ``b`` is bit for bit ``PlatoonEnv`` reset with ``seed=s + b`` and
given the same actions, across its automatic resets too (tests/rl/test_vector.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from grdf.errors import ConfigError
from grdf.rl.env import PlatoonDriver, PlatoonEnv, PlatoonEnvConfig
from grdf.sim.batch import SimulatorBatch


class PlatoonVectorEnv(VectorEnv):
    """``num_envs`` platoon episodes of one ``PlatoonEnvConfig`` stepped together."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, config: PlatoonEnvConfig | None = None) -> None:
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ConfigError("num_envs", num_envs, "an integer >= 1")
        self.config = config if config is not None else PlatoonEnvConfig()
        self.num_envs = int(num_envs)
        single = PlatoonEnv(self.config)  # the spaces of one episode
        self.single_observation_space = single.observation_space
        self._obs_shape: tuple[int, ...] = single.observation_space.shape or ()
        self.single_action_space = single.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        sim_config = self.config.sim_config()
        self.batch = SimulatorBatch(sim_config, self.num_envs)
        self.drivers = [PlatoonDriver(self.config, sim_config) for _ in range(self.num_envs)]
        self.rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every env; env ``b`` gets ``seed + b`` (or ``seed[b]``)."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + b for b in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ConfigError("seed", f"{len(seeds)} seeds", f"one int or {self.num_envs}")
        obs = [self._reset_one(b, s) for b, s in enumerate(seeds)]
        self._autoreset[:] = False
        return np.stack(obs), self._infos([d.info() for d in self.drivers])

    def _reset_one(self, b: int, seed: int | None) -> np.ndarray:
        if seed is not None:
            self.rngs[b] = seeding.np_random(seed)[0]
        inp = self.batch.reset_episode(b, self.rngs[b])
        self.drivers[b].reset(inp, self.rngs[b])
        return self.drivers[b].first_observation(self.rngs[b])

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """One decision period of every env (``NEXT_STEP`` autoreset)."""
        n, period = self.num_envs, self.config.decision_period
        acts = list(actions)
        if len(acts) != n:
            raise ConfigError("actions", f"{len(acts)} actions", f"{n}, one per env")
        live = ~self._autoreset
        for k in np.flatnonzero(live).tolist():
            self.drivers[k].begin(acts[k])
        # Episodes to be reset (already on a throw-away generator) step along unseen and
        # are reset after the period.
        running = live.copy()
        collided = np.zeros(n, dtype=bool)
        ended = np.zeros(n, dtype=bool)  # reached the episode's duration
        steps = np.zeros(n, dtype=np.int64)
        for _ in range(period):
            if not running.any():
                break
            infos = self.batch.step_driven(
                [d.commands() if live_b else None for d, live_b in zip(self.drivers, running)])
            inputs = self.batch.control_inputs()
            for k in np.flatnonzero(running).tolist():
                self.drivers[k].inp = inputs[k]
                steps[k] += 1
                collided[k] |= infos[k].platoon_collision
                ep = self.batch.episodes[k]
                ended[k] = ep.step_count >= ep.config.steps
                if collided[k] or ended[k]:
                    # Frozen here: the batch may step it on, unseen and on a throw-away
                    # generator, until it is reset from its own one.
                    running[k] = False
                    ep.rng = np.random.default_rng(0)
        obs = np.zeros((n, *self._obs_shape), dtype=np.float32)
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        env_infos: list[dict[str, Any]] = []
        for b in range(n):
            drv = self.drivers[b]
            if live[b]:
                obs[b] = drv.observe(drv.current(), int(steps[b]), self.rngs[b])
                rewards[b], terminated[b], truncated[b], info = drv.score(
                    bool(collided[b]), bool(ended[b]))
            else:
                obs[b] = self._reset_one(b, None)
                info = drv.info()
            env_infos.append(info)
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, self._infos(env_infos)

    def _infos(self, infos: list[dict[str, Any]]) -> dict[str, Any]:
        """Gymnasium's vector info dict: each key an array over envs, plus ``_key`` masks."""
        out: dict[str, Any] = {}
        for b, info in enumerate(infos):
            out = self._add_info(out, info, b)
        return out
