"""``grdf bench [NAME]``: the speed benchmarks of :mod:`grdf.bench`, each with its options."""

from __future__ import annotations

import argparse
from functools import partial
from types import ModuleType

from grdf.bench import BENCHMARKS, load, missing_requirement, run_checked


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``grdf bench`` and one sub-command per benchmark to the subcommands."""
    b = sub.add_parser("bench", help="speed benchmarks, as ratios against a peer in the same run",
                       description="Without a name: every benchmark on its defaults. "
                       "grdf bench NAME --help shows that benchmark's options.")
    b.set_defaults(run=run_all)
    names = b.add_subparsers(dest="benchmark", metavar="NAME", parser_class=type(b))
    for name in BENCHMARKS:
        module = load(name)
        p = names.add_parser(name, help=module.DESCRIPTION.strip().splitlines()[0],
                             description=module.DESCRIPTION)
        module.add_arguments(p)
        p.set_defaults(run=partial(_run_one, module))


def _run_one(module: ModuleType, args: argparse.Namespace) -> int:
    run_checked(module, args)
    return 0


def run_all(args: argparse.Namespace) -> int:
    """Every benchmark on its defaults; one that cannot run here says why and is skipped."""
    for name in BENCHMARKS:
        module = load(name)
        why = missing_requirement(module)
        print(f"== grdf bench {name} ==")
        if why is not None:
            print(f"skipped: {why}")
            continue
        p = argparse.ArgumentParser()
        module.add_arguments(p)
        module.run(p.parse_args([]))
    return 0
