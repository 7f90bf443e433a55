"""Benchmarks behind ``grdf bench`` and the scripts under ``benchmarks/``.

:data:`BENCHMARKS` names every benchmark module of this package; :func:`run` runs one by
name with its own arguments (what ``grdf bench NAME ...`` and ``python -m grdf.bench NAME
...`` do).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence

from grdf.errors import ConfigError

__all__ = ["BENCHMARKS", "run"]

BENCHMARKS: tuple[str, ...] = ("sim", "planner", "pdi", "game")


def run(name: str, argv: Sequence[str] | None = None) -> None:
    """Run benchmark ``name`` (one of :data:`BENCHMARKS`) with its command-line arguments."""
    if name not in BENCHMARKS:
        raise ConfigError("benchmark", name, f"one of {', '.join(BENCHMARKS)}")
    module = importlib.import_module(f"grdf.bench.{name}")
    module.main(list(argv) if argv is not None else [])
