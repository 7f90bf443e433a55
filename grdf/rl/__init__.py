"""grdf.rl: the simulator as a Gymnasium environment (observation, reward, env, vector env),
PPO training (:mod:`grdf.rl.train`) and the NumPy policy runner (:mod:`grdf.rl.policy`).

Importing the package registers ``grdf/Platoon-v0`` and the upper layer's
``grdf/PlatoonReorg-v0`` (action: the platoon configuration) with Gymnasium, so
``gymnasium.make("grdf/Platoon-v0", config=PlatoonEnvConfig(...))`` works, and
``gymnasium.make_vec("grdf/Platoon-v0", num_envs=8, config=...)`` gives a
``PlatoonVectorEnv`` (its vector entry point).  The names below are loaded on first use,
so importing a submodule (the ``grdf train`` parser, the policy runner) stays light.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

import gymnasium

ENV_ID = "grdf/Platoon-v0"
REORG_ENV_ID = "grdf/PlatoonReorg-v0"  # the upper layer's env (grdf.rl.reorg_env)
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="grdf.rl.env:PlatoonEnv",
                       vector_entry_point="grdf.rl.vector:PlatoonVectorEnv")
if REORG_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=REORG_ENV_ID, entry_point="grdf.rl.reorg_env:PlatoonReorgEnv",
                       vector_entry_point="grdf.rl.reorg_env:PlatoonReorgVectorEnv")

_HOMES = {
    "FEATURES": "grdf.rl.observation",
    "ObservationParams": "grdf.rl.observation",
    "PlatoonEnv": "grdf.rl.env",
    "PlatoonEnvConfig": "grdf.rl.env",
    "PlatoonVectorEnv": "grdf.rl.vector",
    "PlatoonReorgEnv": "grdf.rl.reorg_env",
    "PlatoonReorgVectorEnv": "grdf.rl.reorg_env",
    "ReorgEnvConfig": "grdf.rl.reorg_env",
    "ReorgRewardParams": "grdf.rl.reorg_reward",
    "RewardParams": "grdf.rl.reward",
    "RewardTerms": "grdf.rl.reward",
    "platoon_reward": "grdf.rl.reward",
}

if TYPE_CHECKING:
    from grdf.rl.env import PlatoonEnv, PlatoonEnvConfig
    from grdf.rl.observation import FEATURES, ObservationParams
    from grdf.rl.reorg_env import PlatoonReorgEnv, PlatoonReorgVectorEnv, ReorgEnvConfig
    from grdf.rl.reorg_reward import ReorgRewardParams
    from grdf.rl.reward import RewardParams, RewardTerms, platoon_reward
    from grdf.rl.vector import PlatoonVectorEnv


def __getattr__(name: str) -> Any:
    """The package's names, imported from their modules on first use."""
    if name not in _HOMES:
        raise AttributeError(f"module 'grdf.rl' has no attribute {name!r}")
    return getattr(importlib.import_module(_HOMES[name]), name)


__all__ = [
    "ENV_ID",
    "REORG_ENV_ID",
    "FEATURES",
    "ObservationParams",
    "PlatoonEnv",
    "PlatoonEnvConfig",
    "PlatoonReorgEnv",
    "PlatoonReorgVectorEnv",
    "PlatoonVectorEnv",
    "ReorgEnvConfig",
    "ReorgRewardParams",
    "RewardParams",
    "RewardTerms",
    "platoon_reward",
]
