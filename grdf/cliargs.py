"""The command line's one validation layer: argument types, output paths, the parser class.

Every option of ``grdf`` (and of ``grdf bench <name>``, ``python benchmarks/*.py``) is
parsed by one of the types below, so a value outside its range is refused by argparse with
one line naming the option and the allowed range, before any work starts.  Domain checks
that need several values (a snapshot time within the episode, say) are the dataclasses'
``__post_init__`` (``ConfigError``); :func:`grdf.cli.main` turns both into exit code 2.

Output paths are checked in two steps: their form at parse time (:func:`out_dir`,
:func:`out_file`: not empty, the right suffix, not a directory where a file is wanted),
then, still before any work, :func:`prepare_out_dir` / :func:`prepare_out_file` create the
directory and prove it is writable.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

from grdf.errors import ConfigError, one_line
from grdf.sim.config import MAX_DURATION

SEED_MAX = 2**31 - 1  # [-] largest base seed (numpy takes any, but a bound keeps it readable)


class Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Help with every option's default appended (flags: off; no default: not set), unless
    its help already says it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default is argparse.SUPPRESS or not action.option_strings:
            return text  # (positionals and subcommands have no default to show)
        if action.nargs == 0:
            return f"{text} (default: off)"
        if action.default is None:
            return f"{text} (default: not set)"
        if isinstance(action.default, (list, tuple)):
            return f"{text} (default: {' '.join(map(str, action.default))})"
        return f"{text} (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit code 2."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """Print one line and exit 2."""
        print(f"{self.prog}: error: {one_line(message)}", file=sys.stderr)
        raise SystemExit(2)


def _refuse(text: str, allowed: str) -> NoReturn:
    raise argparse.ArgumentTypeError(f"{text!r} is not allowed: {allowed}")


def integer(low: int, high: int) -> Callable[[str], int]:
    """Argument type: an integer in [low, high]."""
    allowed = f"an integer in [{low}, {high}]"

    def parse(text: str) -> int:
        try:
            value = int(text.strip())
        except ValueError:
            _refuse(text, allowed)
        if not low <= value <= high:
            _refuse(text, allowed)
        return value

    parse.__name__ = "integer"
    return parse


def count(text: str) -> int:
    """Argument type: a budget of steps, an integer also written as ``1e6`` or ``1_000_000``
    (its range is the config's check, which names the field)."""
    try:
        return int(text.strip())
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value.is_integer()):
        _refuse(text, "an integer (1e6 and 1_000_000 allowed)")
    return int(value)


def json_object(text: str) -> dict[str, Any]:
    """Argument type: a JSON object, written out or in a ``.json`` file named by the text."""
    source = text
    if text.strip().endswith(".json") and not text.lstrip().startswith("{"):
        try:
            source = Path(text.strip()).read_text()
        except OSError as exc:
            _refuse(text, f"a JSON object or a readable .json file ({exc.strerror})")
    try:
        value = json.loads(source)
    except ValueError as exc:
        _refuse(text, f"a JSON object ({exc})")
    if not isinstance(value, dict):
        _refuse(text, f"a JSON object {{...}}, not a {type(value).__name__}")
    return value


def seed(text: str) -> int:
    """Argument type: a base seed, an integer in [0, SEED_MAX]."""
    return integer(0, SEED_MAX)(text)


def real(low: float | None = None, high: float | None = None, *,
         low_open: bool = False) -> Callable[[str], float]:
    """Argument type: a finite number, optionally within [low, high] ((low, high] if
    ``low_open``)."""
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    allowed = (f"a finite number in {'(' if low_open or low is None else '['}{lo}, {hi}"
               f"{')' if high is None else ']'}")

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            _refuse(text, allowed)
        ok = math.isfinite(value)
        if ok and low is not None:
            ok = value > low if low_open else value >= low
        if ok and high is not None:
            ok = value <= high
        if not ok:
            _refuse(text, allowed)
        return value

    parse.__name__ = "real"
    return parse


def reals(low: float | None = None, high: float | None = None,
          most: int = 50) -> Callable[[str], tuple[float, ...]]:
    """Argument type: a comma-separated list of 1 to ``most`` distinct finite numbers, each
    within [low, high] (as :func:`real`), in ascending order."""
    one = real(low, high)

    def parse(text: str) -> tuple[float, ...]:
        items = [s.strip() for s in text.split(",")]
        if not 1 <= len(items) <= most or not all(items):
            _refuse(text, f"a comma-separated list of 1 to {most} numbers")
        values = []
        for item in items:
            try:
                values.append(one(item))
            except argparse.ArgumentTypeError as exc:
                _refuse(text, f"each item {str(exc).split(': ', 1)[1]} ({item!r} is not)")
        if len(set(values)) < len(values):
            _refuse(text, "each number once")
        return tuple(sorted(values))

    parse.__name__ = "reals"
    return parse


def names(choices: Sequence[str], accept: Callable[[str], bool] | None = None,
          also: str = "", refusal: Callable[[str], str | None] | None = None
          ) -> Callable[[str], tuple[str, ...]]:  # fmt: skip
    """Argument type: a comma-separated list of distinct names out of ``choices`` (or that
    ``accept`` accepts; ``also`` says which in the refusal), at least one.  ``refusal``, when
    it returns a text for a refused name, says instead what is wrong with that name."""
    known = ", ".join(choices) + (f", or {also}" if also else "")

    def parse(text: str) -> tuple[str, ...]:
        items = [s.strip() for s in text.split(",")]
        if not any(items):
            _refuse(text, f"a comma-separated list of one or more of {known}")
        for item in items:
            if item not in choices and not (accept is not None and accept(item)):
                _refuse(text, _unknown_item(item, text, known, refusal))
        dup = sorted({s for s in items if items.count(s) > 1})
        if dup:
            _refuse(text, f"each name once ({', '.join(dup)} repeated)")
        return tuple(items)

    parse.__name__ = "names"
    return parse


def _unknown_item(item: str, text: str, known: str,
                  refusal: Callable[[str], str | None] | None) -> str:
    """The refusal of one unknown ``item`` of the list ``text``: ``refusal``'s reason when it
    has one, else which names are allowed (an empty item: how to write the list)."""
    if not item:
        return f"an empty name in the list; give one or more of {known}, separated by commas"
    why = refusal(item) if refusal is not None else None
    reason = why or (f"one of {known}" if item == text else f"is not one of {known}")
    return reason if item == text else f"{item!r}{':' if why else ''} {reason}"


def name(choices: Sequence[str], accept: Callable[[str], bool] | None = None,
         also: str = "", refusal: Callable[[str], str | None] | None = None
         ) -> Callable[[str], str]:  # fmt: skip
    """Argument type: one name out of ``choices`` (or that ``accept`` accepts); ``refusal``
    as in :func:`names`."""
    known = ", ".join(choices) + (f", or {also}" if also else "")

    def parse(text: str) -> str:
        if text not in choices and not (accept is not None and accept(text)):
            why = refusal(text) if refusal is not None else None
            _refuse(text, why or f"one of {known}")
        return text

    parse.__name__ = "name"
    return parse


def text(value: str) -> str:
    """Argument type: a non-empty text without NUL or line breaks."""
    if not value.strip() or any(c in value for c in "\0\n\r"):
        _refuse(value, "a non-empty text on one line")
    return value


def _path_text(text: str, what: str) -> Path:
    if not text.strip():
        _refuse(text, f"{what}, not empty")
    if "\0" in text:
        _refuse(text, f"{what} without NUL characters")
    return Path(text)


def out_dir(text: str) -> Path:
    """Argument type: an output directory (not empty, not an existing file)."""
    path = _path_text(text, "a directory path")
    if path.exists() and not path.is_dir():
        _refuse(text, "a directory, but it is an existing file")
    return path


def out_file(*suffixes: str) -> Callable[[str], Path]:
    """Argument type: an output file whose name ends in one of ``suffixes`` (the format),
    not an existing directory."""
    allowed = f"a file name ending in {' or '.join(suffixes)}"

    def parse(text: str) -> Path:
        path = _path_text(text, allowed)
        if path.suffix.lower() not in suffixes:
            _refuse(text, allowed)
        if path.is_dir():
            _refuse(text, f"{allowed}, but it is an existing directory")
        return path

    parse.__name__ = "out_file"
    return parse


def _writable_dir(path: Path, option: str) -> None:
    """Create ``path`` (and parents) and prove a file can be written in it."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise ConfigError(option, str(path), f"a writable directory ({exc.strerror or exc})"
                          ) from None


def prepare_out_dir(path: Path, option: str) -> Path:
    """Create the output directory now, before any work, or raise ConfigError."""
    if path.exists() and not path.is_dir():
        raise ConfigError(option, str(path), "a directory, but it is an existing file")
    _writable_dir(path, option)
    return path


def prepare_out_file(path: Path, option: str) -> Path:
    """Create the output file's directory now and prove it writable, or raise ConfigError."""
    if path.is_dir():
        raise ConfigError(option, str(path), "a file, but it is an existing directory")
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(option, str(path), "a writable file")
    _writable_dir(path.parent, option)
    return path


def distinct_outputs(paths: Mapping[str, Path | None]) -> None:
    """Raise ConfigError when two output options (option name -> path) name the same file."""
    seen: dict[Path, str] = {}
    for option, path in paths.items():
        if path is None:
            continue
        key = Path(os.path.abspath(path))
        if key in seen:
            raise ConfigError(option, str(path), f"another file than {seen[key]}'s")
        seen[key] = option


class Distinct(argparse.Action):
    """Store a list option (``nargs="+"``) whose values must all differ."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        """Refuse repeated values, else store the list."""
        items = list(values) if isinstance(values, (list, tuple)) else [values]
        dup = sorted({v for v in items if items.count(v) > 1})
        if dup:
            parser.error(f"argument {option_string}: each value once "
                         f"({', '.join(map(str, dup))} repeated)")
        setattr(namespace, self.dest, items)


def add_duration_option(p: argparse.ArgumentParser, default: str = "the scenario's, 40 s"
                        ) -> None:
    """The episode-length option of the commands that run episodes."""
    p.add_argument("--duration", type=real(0.0, MAX_DURATION, low_open=True), default=None,
                   help=f"[s] episode length, at least one simulation step (1/15 s at "
                   f"15 Hz), at most {MAX_DURATION:g} (default: {default})")
