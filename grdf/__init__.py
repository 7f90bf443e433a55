"""grdf: Game/RL Dual-layer decision Framework for multi-lane platoon reorganisation."""

from grdf.errors import ConfigError

__all__ = ["ConfigError", "__version__"]
__version__ = "0.1.0"
