"""The policies shipped in the package: which methods have one, where they lie.

``grdf/rl/policies/<method>.npz`` + ``.json`` for GRDF, GRDF-GT and RRL, made by
``scripts/train_policies.sh``. This module needs only the file names, so that the method
registry (and with it the command line) can name the methods without importing the envs
(:mod:`grdf.rl.reorg_policy` runs the policies).
"""

from __future__ import annotations

from pathlib import Path

from grdf.errors import ConfigError
from grdf.rl.policy import policy_paths

POLICY_DIR = Path(__file__).parent / "policies"  # the shipped policies
METHODS = ("grdf", "grdf-gt", "rrl")  # one shipped policy each


def shipped_policy(method: str) -> Path:
    """The stem of the policy shipped for ``method``; ConfigError if it is not there."""
    if method not in METHODS:
        raise ConfigError("method", method, f"one of {', '.join(METHODS)}")
    stem = POLICY_DIR / method
    npz, meta = policy_paths(stem)
    if not (npz.is_file() and meta.is_file()):
        raise ConfigError("policy", str(npz), "a shipped policy: run scripts/train_policies.sh")
    return stem
