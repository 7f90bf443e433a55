"""Many ``PlatoonEnv`` episodes as one Gymnasium ``VectorEnv`` over a ``SimulatorBatch``.

All episodes' simulators share one set of vehicle arrays (:mod:`grdf.sim.batch`), so a
vector step costs about one simulation step of all their vehicles, not one per env.
Autoreset follows Gymnasium's ``NEXT_STEP`` mode by default: the step after an episode
ends resets it (its action is ignored; reward 0, not terminated).  With
``autoreset_mode=AutoresetMode.SAME_STEP`` an episode that ends is reset in the same
step: the step returns the new episode's first observation and info, and the ended
episode's last ones in ``info["final_obs"]`` and ``info["final_info"]`` (Gymnasium's
convention, which is stable-baselines3's too).  ``reset(seed=s)`` seeds env ``b`` with
``s + b``, so env ``b`` is bit for bit ``PlatoonEnv`` reset with ``seed=s + b`` and given
the same actions, across its automatic resets too, in either mode (tests/rl/test_vector.py).

Replay (what a training checkpoint needs instead of pickling the simulator):
``start_states[b]`` is the state of env ``b``'s generator when its current episode began,
and ``reset(options={"reset_mask": m, "start_states": s})`` starts the envs in ``m`` from
such states (the others go on untouched).  Starting from ``start_states[b]`` and taking
the same actions again gives env ``b``'s current state bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from grdf.errors import ConfigError, check_int, check_options
from grdf.rl.env import PlatoonEnv, PlatoonEnvConfig, driver_commands, env_config
from grdf.sim.batch import SimulatorBatch

RESET_OPTIONS = ("reset_mask", "start_states")  # the keys reset(options=...) reads


class _Period(NamedTuple):
    """What one decision period did to each env: (num_envs,) arrays."""

    collided: np.ndarray  # a platoon vehicle collided
    ended: np.ndarray  # the episode reached its duration
    steps: np.ndarray  # simulation steps driven


class PlatoonVectorEnv(VectorEnv):
    """``num_envs`` platoon episodes of one ``PlatoonEnvConfig`` stepped together."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    env_class: type[PlatoonEnv] = PlatoonEnv  # the lone env whose episodes these are

    def __init__(self, num_envs: int, config: PlatoonEnvConfig | Mapping[str, Any] | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **fields: Any
                 ) -> None:
        """``num_envs`` episodes of ``config`` (as the lone env takes it, keyword ``fields``
        included)."""
        check_int("num_envs", num_envs, 1, None)
        self.autoreset_mode = autoreset_mode_of(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.config = env_config(config, self.env_class.config_class, fields)
        self.num_envs = int(num_envs)
        single = self.env_class(self.config)  # the spaces of one episode
        self.single_observation_space = single.observation_space
        self._obs_shape: tuple[int, ...] = single.observation_space.shape or ()
        self.single_action_space = single.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        sim_config = self.config.sim_config()
        self.batch = SimulatorBatch(sim_config, self.num_envs)
        self.drivers = [single.driver_class(self.config, sim_config)
                        for _ in range(self.num_envs)]
        self.rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self.start_states: list[dict[str, Any]] = [dict(r.bit_generator.state)
                                                   for r in self.rngs]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._obs = np.zeros((self.num_envs, *self._obs_shape), dtype=np.float32)

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every env (or those of ``options["reset_mask"]``); env ``b`` gets ``seed + b``
        (or ``seed[b]``), or starts from ``options["start_states"][b]`` where that is given."""
        seeds = self._seeds(seed)
        opts = check_options(options, RESET_OPTIONS)
        mask = np.ones(self.num_envs, dtype=bool)
        if "reset_mask" in opts:
            mask = np.asarray(opts["reset_mask"], dtype=bool).reshape(-1)
            if mask.size != self.num_envs:
                raise ConfigError("reset_mask", f"{mask.size} flags", f"{self.num_envs}")
        states = list(opts.get("start_states", [None] * self.num_envs))
        if len(states) != self.num_envs:
            raise ConfigError("start_states", f"{len(states)} states", f"{self.num_envs}")
        infos: dict[str, Any] = {}
        for b in np.flatnonzero(mask).tolist():
            if states[b] is not None:
                self.rngs[b] = generator_from_state(states[b])
            self._obs[b] = self._reset_one(b, None if states[b] is not None else seeds[b])
            infos = self._add_info(infos, self.drivers[b].info(), b)
        self._autoreset[mask] = False
        return self._obs.copy(), infos

    def _seeds(self, seed: int | list[int | None] | None) -> list[int | None]:
        """One seed (or None) per env: every seed an integer >= 0 (Python or NumPy)."""
        if seed is None:
            return [None] * self.num_envs
        if not is_sequence(seed):
            check_int("seed", seed, 0, None)
            return [int(seed) + b for b in range(self.num_envs)]  # type: ignore[arg-type]
        seeds = list(seed)  # type: ignore[arg-type]
        if len(seeds) != self.num_envs:
            raise ConfigError("seed", f"{len(seeds)} seeds", f"one int or {self.num_envs}")
        for b, s in enumerate(seeds):
            if s is not None:
                check_int(f"seed[{b}]", s, 0, None)
        return [None if s is None else int(s) for s in seeds]

    def _reset_one(self, b: int, seed: int | None) -> np.ndarray:
        if seed is not None:
            self.rngs[b] = seeding.np_random(seed)[0]
        self.start_states[b] = dict(self.rngs[b].bit_generator.state)
        inp = self.batch.reset_episode(b, self.rngs[b])
        self.drivers[b].reset(inp, self.rngs[b])
        return self.drivers[b].first_observation(self.rngs[b])

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """One decision period of every env (autoreset as ``autoreset_mode`` says)."""
        checked = self._checked_actions(actions)
        live = ~self._autoreset
        for k in np.flatnonzero(live).tolist():
            self.drivers[k].take(checked[k])
        period = self._drive_period(live)
        obs, rewards, terminated, truncated, out = self._outcomes(live, period)
        self._autoreset = ((terminated | truncated)
                           if self.autoreset_mode == AutoresetMode.NEXT_STEP
                           else np.zeros(self.num_envs, dtype=bool))
        self._obs = obs
        return obs.copy(), rewards, terminated, truncated, out

    def _checked_actions(self, actions: Any) -> list[Any]:
        """Every env's action, each checked (as the single env's action space says) before
        any is taken."""
        n = self.num_envs
        acts = list(actions) if is_sequence(actions) else None
        if acts is None or len(acts) != n:
            raise ConfigError("actions", actions if acts is None else f"{len(acts)} actions",
                              f"{n}, one per env")
        return [d.check_action(a, f"actions[{k}]")
                for k, (d, a) in enumerate(zip(self.drivers, acts))]

    def _drive_period(self, live: np.ndarray) -> _Period:
        """Drive the ``live`` envs for one decision period, every running env's planner
        requests in one planner call (bit for bit each alone). Episodes to be reset (already
        on a throw-away generator) step along unseen and are reset after the period."""
        n = self.num_envs
        running = live.copy()
        out = _Period(np.zeros(n, dtype=bool), np.zeros(n, dtype=bool),
                      np.zeros(n, dtype=np.int64))  # fmt: skip
        for _ in range(self.config.decision_period):
            if not running.any():
                break
            idx = np.flatnonzero(running).tolist()
            cmds: list[Any] = [None] * n
            for k, c in zip(idx, driver_commands([self.drivers[k] for k in idx])):
                cmds[k] = c
            infos = self.batch.step_driven(cmds)
            inputs = self.batch.control_inputs()
            for k in idx:
                self.drivers[k].inp = inputs[k]
                out.steps[k] += 1
                out.collided[k] |= infos[k].platoon_collision
                ep = self.batch.episodes[k]
                out.ended[k] = ep.step_count >= ep.config.steps
                if out.collided[k] or out.ended[k]:
                    # Frozen here: the batch may step it on, unseen and on a throw-away
                    # generator, until it is reset from its own one.
                    running[k] = False
                    ep.rng = np.random.default_rng(0)
        return out

    def _outcomes(self, live: np.ndarray, period: _Period
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Observations, rewards, flags and infos after a period (autoreset included)."""
        n = self.num_envs
        obs = np.zeros((n, *self._obs_shape), dtype=np.float32)
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        out: dict[str, Any] = {}
        for b in range(n):
            drv = self.drivers[b]
            if live[b]:
                obs[b] = drv.observe(drv.current(), int(period.steps[b]), self.rngs[b])
                rewards[b], terminated[b], truncated[b], info = drv.score(
                    bool(period.collided[b]), bool(period.ended[b]))
            else:
                obs[b] = self._reset_one(b, None)
                info = drv.info()
            if self.autoreset_mode == AutoresetMode.SAME_STEP and (terminated[b] or truncated[b]):
                out = self._add_info(out, {"final_obs": obs[b].copy(), "final_info": info}, b)
                obs[b] = self._reset_one(b, None)
                info = drv.info()
            out = self._add_info(out, info, b)
        return obs, rewards, terminated, truncated, out


def is_sequence(value: Any) -> bool:
    """Whether ``value`` is a list, tuple or an array of at least one dimension (one entry
    per env)."""
    return isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray)
                                                and value.ndim >= 1)


def autoreset_mode_of(mode: AutoresetMode | str) -> AutoresetMode:
    """``NEXT_STEP`` or ``SAME_STEP`` (``DISABLED`` is not supported)."""
    try:
        got = AutoresetMode(mode)
    except ValueError:
        got = None
    if got not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        raise ConfigError("autoreset_mode", mode, "NextStep or SameStep")
    return got


def generator_from_state(state: dict[str, Any]) -> np.random.Generator:
    """A NumPy generator in the given ``bit_generator.state``."""
    bit = getattr(np.random, str(state["bit_generator"]))()
    bit.state = state
    return np.random.Generator(bit)
