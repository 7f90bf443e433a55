"""grdf: Game/RL Dual-layer decision Framework for multi-lane platoon reorganisation.

Importing ``grdf`` registers its Gymnasium environments (``grdf/Platoon-v0`` and
``grdf/PlatoonReorg-v0``, see :mod:`grdf.rl`), as ``import highway_env`` does for its own, so
``gymnasium.make("grdf/PlatoonReorg-v0")`` works after ``import grdf`` and
``gymnasium.make("grdf:grdf/PlatoonReorg-v0")`` works without any import.
"""

import grdf.rl  # noqa: F401  (registers the envs; its other names load on first use)
from grdf.errors import ConfigError

__all__ = ["ConfigError", "__version__"]
__version__ = "0.1.0"
