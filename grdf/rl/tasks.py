"""What ``grdf train --method NAME`` trains: a registered env id and how to configure it.

Each :class:`TrainTask` names a Gymnasium id with a vector entry point (the training
loop makes its envs with ``gymnasium.make_vec``, :class:`grdf.rl.shards.EnvBlock`) and
builds that env's constructor arguments for a scenario, an episode duration and the
``--env-config`` changes (``env_kwargs(scenario, duration, changes)``; :func:`env_config`
applies the changes and refuses those to the fields the task fixes).  Today: the platoon env
``grdf/Platoon-v0`` with lane actions (``platoon-lanes``) or continuous ones
(``platoon-continuous``), and the paper's methods on the reorganisation env
``grdf/PlatoonReorg-v0`` (action: the configuration): ``grdf`` (coalition game with J_tr),
``grdf-gt`` (with -PDI) and ``rrl`` (RRL's rules).

An env that trains here has a ``SAME_STEP`` vector version with the replay contract of
:mod:`grdf.rl.vector` (``start_states``; ``reset`` with ``reset_mask`` and
``start_states``) and puts ``platoon_crashed`` and ``mean_speed`` [m/s] in its info.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from grdf.errors import ConfigError
from grdf.rl import ENV_ID, FEATURES, REORG_ENV_ID
from grdf.rl.env import PlatoonEnvConfig, env_config_from
from grdf.rl.reorg_env import STATE_ROW, ReorgEnvConfig

C = TypeVar("C", bound=PlatoonEnvConfig)
EnvKwargs = Callable[[str, float, Mapping[str, Any]], dict[str, Any]]
# the env-config fields grdf train's own options set (not to be changed by --env-config)
SET_BY_OPTIONS = {"scenario": "--scenario", "duration": "--duration", "lower": "--method",
                  "action_type": "--method"}


@dataclass(frozen=True)
class TrainTask:
    """A trainable method: env id, its kwargs for (scenario, duration) and their description."""

    name: str
    env_id: str
    env_kwargs: EnvKwargs  # (scenario, episode duration [s], env-config changes) -> env kwargs
    describe: Callable[[Mapping[str, Any]], dict[str, Any]]  # kwargs -> env_config, observation_layout
    summary: str  # one line for --help


TASKS: dict[str, TrainTask] = {}


def register_task(task: TrainTask) -> None:
    """Make ``task`` available as ``grdf train --method task.name``."""
    TASKS[task.name] = task


def get_task(name: str) -> TrainTask:
    """The task called ``name``; ConfigError naming the known ones otherwise."""
    if name not in TASKS:
        raise ConfigError("method", name, f"one of {', '.join(sorted(TASKS))}")
    return TASKS[name]


def env_config(cls: type[C], fixed: Mapping[str, Any], changes: Mapping[str, Any]) -> C:
    """The env configuration ``cls`` of ``fixed`` (scenario, duration, method's fields) with
    ``changes`` (``grdf train --env-config``: fields to change, nested as the config is);
    ConfigError naming ``env_config.<field>`` for a bad change or one of ``fixed``'s."""
    if not isinstance(changes, Mapping):
        raise ConfigError("env_config", changes, "a mapping of env configuration fields")
    for key in changes:
        if key in fixed:
            raise ConfigError(f"env_config.{key}", changes[key],
                              f"not changed here: {SET_BY_OPTIONS.get(key, 'the task')} sets it")
    return env_config_from(cls, {**changes, **fixed}, "env_config")


def platoon_layout(config: PlatoonEnvConfig, platoon_size: int) -> dict[str, Any]:
    """The rows and columns of a ``PlatoonEnv`` observation (for the policy's JSON)."""
    rows = (["platoon 0 (leader; absolute)"]
            + [f"platoon {i} (relative to the leader)" for i in range(1, platoon_size)]
            + [f"other {k} (number {k} by distance to the leader; relative)"
               for k in range(1, config.observation.k_nearest + 1)])
    return {"rows": rows, "features": list(FEATURES),
            "scales": dataclasses.asdict(config.observation)}


def _platoon_task(action_type: str) -> TrainTask:
    def kwargs(scenario: str, duration: float, changes: Mapping[str, Any]) -> dict[str, Any]:
        fixed = {"scenario": scenario, "duration": duration, "action_type": action_type}
        return {"config": env_config(PlatoonEnvConfig, fixed, changes)}

    def describe(kw: Mapping[str, Any]) -> dict[str, Any]:
        cfg: PlatoonEnvConfig = kw["config"]
        n = cfg.sim_config().platoon.size
        return {"env_config": dataclasses.asdict(cfg),
                "observation_layout": platoon_layout(cfg, n)}

    return TrainTask(f"platoon-{action_type}", ENV_ID, kwargs, describe,
                     f"{ENV_ID} with {action_type} actions (one agent drives the platoon)")


register_task(_platoon_task("lanes"))
register_task(_platoon_task("continuous"))


def _reorg_task(lower: str, summary: str) -> TrainTask:
    def kwargs(scenario: str, duration: float, changes: Mapping[str, Any]) -> dict[str, Any]:
        fixed = {"scenario": scenario, "duration": duration, "lower": lower}
        return {"config": env_config(ReorgEnvConfig, fixed, changes)}

    def describe(kw: Mapping[str, Any]) -> dict[str, Any]:
        cfg: ReorgEnvConfig = kw["config"]
        layout = platoon_layout(cfg, cfg.sim_config().platoon.size)
        layout["rows"].append(STATE_ROW)
        return {"env_config": dataclasses.asdict(cfg), "observation_layout": layout}

    return TrainTask(lower, REORG_ENV_ID, kwargs, describe, summary)


register_task(_reorg_task("grdf", f"GRDF: {REORG_ENV_ID}, PPO over configurations + game (J_tr)"))
register_task(_reorg_task("grdf-gt", f"GRDF-GT: {REORG_ENV_ID} with the game's -PDI term"))
register_task(_reorg_task("rrl", f"RRL: {REORG_ENV_ID} with the rule-based lower layer"))
