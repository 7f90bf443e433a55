"""Benchmarks behind ``grdf bench`` and the scripts under ``benchmarks/``.

A benchmark is a module ``grdf.bench.<name>`` whose name is listed in :data:`BENCHMARKS`;
``grdf bench <name> --help`` then shows its options.  The module defines

- ``DESCRIPTION``: what it measures, one paragraph (its ``--help`` text);
- ``add_arguments(parser)``: its options, typed with :mod:`grdf.cliargs` so every value
  outside its range is refused with one line (exit 2) before anything runs;
- ``run(args)``: run it and print its table;
- optionally ``requirement() -> str | None``: why it cannot run on this installation (a
  missing package, and how to install it), or None;
- ``main(argv=None)``: ``standalone(__name__, argv)``, for ``python benchmarks/<name>.py``.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Sequence
from types import ModuleType

from grdf.cliargs import Parser
from grdf.errors import ConfigError, InputError

BENCHMARKS: tuple[str, ...] = ("sim", "planner", "pdi", "game", "train", "traffic")


def load(name: str) -> ModuleType:
    """The module of benchmark ``name``."""
    return importlib.import_module(f"grdf.bench.{name}")


def missing_requirement(module: ModuleType) -> str | None:
    """Why ``module``'s benchmark cannot run here, or None."""
    check = getattr(module, "requirement", None)
    return check() if check is not None else None


def run_checked(module: ModuleType, args: argparse.Namespace) -> None:
    """Run a benchmark, or raise InputError saying what it needs."""
    why = missing_requirement(module)
    if why is not None:
        raise InputError("bench", why)
    module.run(args)


def standalone(module_name: str, argv: Sequence[str] | None = None) -> None:
    """Parse ``argv`` with the benchmark's own options and run it (benchmarks/*.py)."""
    module = importlib.import_module(module_name)
    parser = Parser(description=module.DESCRIPTION)
    module.add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        run_checked(module, args)
    except ConfigError as exc:
        parser.error(str(exc))
