"""The ``grdf`` command: one parser built from the subcommand modules, one error funnel.

Adding a subcommand is one line in :data:`COMMANDS`: a module with a function
``register(subparsers)`` that adds its parser (``subparsers.add_parser(name, help=...)``,
options typed with :mod:`grdf.cliargs`) and sets ``run`` (``set_defaults(run=fn)``), where
``fn(args) -> int`` returns the exit code.  ``main`` turns every ``ConfigError`` into one
line on stderr and exit code 2, Ctrl-C into one line and exit code 130, an error of the
system (a full disk, a directory made read-only mid-run: ``OSError``) into one line and exit
code 1, and a closed output pipe (``grdf bench traffic | head``) into a quiet exit 141, as
the shell reports a tool stopped by SIGPIPE.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Sequence

from grdf import __version__
from grdf.cliargs import Parser
from grdf.errors import ConfigError, Interrupted, is_interrupt, one_line

COMMANDS: tuple[str, ...] = (
    "grdf.commands.simulate",
    "grdf.commands.evaluate",
    "grdf.commands.reproduce",
    "grdf.commands.sweep",
    "grdf.commands.bench",
    "grdf.commands.train",
)
EXIT_BAD_INPUT = 2  # [-] argparse's and the README's exit code for bad input
EXIT_INTERRUPTED = 130  # [-] 128 + SIGINT, the shell's code for a Ctrl-C
EXIT_SYSTEM = 1  # [-] the system refused (disk full, permissions): not the input's fault
EXIT_BROKEN_PIPE = 141  # [-] 128 + SIGPIPE: the reader of stdout went away (head, less)


def build_parser() -> argparse.ArgumentParser:
    """The ``grdf`` argument parser with every subcommand of :data:`COMMANDS`."""
    p = Parser(prog="grdf", description="GRDF multi-lane platoon reorganisation "
               "(Kong et al.): simulate, evaluate and benchmark.")
    p.add_argument("--version", action="version", version=f"grdf {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser,
                           metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return p


def _stop_further_interrupts() -> None:
    """Ignore a second Ctrl-C while the first one is being reported."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: nothing to protect
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``grdf`` command; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.run(args))
    except SystemExit as exc:  # --help, --version, and argparse's one-line errors
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except ConfigError as exc:
        print(f"grdf: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Interrupted as exc:
        _stop_further_interrupts()
        print(one_line(exc), file=sys.stderr)
        return EXIT_INTERRUPTED
    except (KeyboardInterrupt, SystemError) as exc:  # (SystemError: Ctrl-C in a numba loop)
        if not is_interrupt(exc):
            raise
        _stop_further_interrupts()
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:  # after BrokenPipeError, which is one
        print(f"grdf: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_SYSTEM


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush of a closed pipe
    does not print an error of its own (the Python docs' "Note on SIGPIPE")."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is no file (captured in tests): nothing to flush
        pass


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
