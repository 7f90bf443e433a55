"""grdf.rl: the simulator as a Gymnasium environment (observation, reward, env, vector env).

Importing the package registers ``grdf/Platoon-v0`` with Gymnasium, so
``gymnasium.make("grdf/Platoon-v0", config=PlatoonEnvConfig(...))`` works, and
``gymnasium.make_vec("grdf/Platoon-v0", num_envs=8, config=...)`` gives a
``PlatoonVectorEnv`` (its vector entry point).
"""

import gymnasium

from grdf.rl.env import PlatoonEnv, PlatoonEnvConfig
from grdf.rl.observation import FEATURES, ObservationParams
from grdf.rl.reward import RewardParams, RewardTerms, platoon_reward
from grdf.rl.vector import PlatoonVectorEnv

ENV_ID = "grdf/Platoon-v0"
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="grdf.rl.env:PlatoonEnv",
                       vector_entry_point="grdf.rl.vector:PlatoonVectorEnv")

__all__ = [
    "ENV_ID",
    "FEATURES",
    "ObservationParams",
    "PlatoonEnv",
    "PlatoonEnvConfig",
    "PlatoonVectorEnv",
    "RewardParams",
    "RewardTerms",
    "platoon_reward",
]
