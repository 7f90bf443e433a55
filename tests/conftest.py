"""Settings and fixtures shared by the whole suite.

Hypothesis' per-example deadline is off everywhere: it is a timing check, and the suite runs
on two worker processes (pytest-xdist, ``-n 2`` in pyproject.toml) beside tests that start
processes of their own, so wall times swing. Speed is measured by ``grdf bench``, not here.
"""

from __future__ import annotations

import textwrap

import pytest
from hypothesis import settings

settings.register_profile("grdf", deadline=None)
settings.load_profile("grdf")

BLOCK_TORCH = textwrap.dedent("""
    import sys

    class NoTorch:  # any import of torch or stable-baselines3 now fails
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("torch", "stable_baselines3"):
                raise ImportError(f"{name} is blocked")

    sys.meta_path.insert(0, NoTorch())
""")


@pytest.fixture
def without_torch() -> str:
    """Python code that makes every later import of torch or stable-baselines3 fail (a
    finder, not ``sys.modules["torch"] = None``, which breaks scipy's array-API probe)."""
    return BLOCK_TORCH
