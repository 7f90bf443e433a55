"""Error types raised on bad input, and the one-line form the command line prints."""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray


class ConfigError(ValueError):
    """A configuration value is outside its allowed range.

    The message names the field and the allowed range, e.g.
    ``lanes_count=7 is outside the allowed range [2, 5]``.
    """

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}={value!r} is not allowed: {allowed}")

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickle by the constructor's arguments, so an error raised in a worker process
        reaches the main process whole."""
        return (type(self), (self.field, self.value, self.allowed))


class InputError(ConfigError):
    """Bad input that is not one value out of range (a damaged file of an earlier run, a
    missing optional package); the message says what is wrong and how to go on."""

    def __init__(self, field: str, message: str) -> None:
        ValueError.__init__(self, message)
        self.field = field
        self.value = None
        self.allowed = message

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickle by the constructor's arguments (see :meth:`ConfigError.__reduce__`)."""
        return (type(self), (self.field, self.allowed))


class Interrupted(Exception):
    """A run was interrupted (Ctrl-C) after saving what it had finished; the message says
    what was saved and how to resume."""


def is_interrupt(exc: BaseException | None) -> bool:
    """Whether ``exc`` is a Ctrl-C: a KeyboardInterrupt, or an error raised because of one.

    A SIGINT that lands while a compiled loop (:mod:`grdf.jit`) calls back into Python
    raises KeyboardInterrupt in the callback, and numba hands it on as a SystemError
    ("returned a result with an exception set") whose cause is that KeyboardInterrupt.
    """
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def one_line(message: object) -> str:
    """``message`` as one line: newlines and runs of blanks folded into single spaces."""
    return " ".join(str(message).split())


def _interval(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    lb = "(" if (low_open or low is None) else "["
    hb = ")" if (high_open or high is None) else "]"
    return f"{lb}{lo}, {hi}{hb}"


def is_real(value: object) -> bool:
    """True for an int or float (Python or NumPy), False for bool, str, None, arrays, ..."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_range(
    field: str,
    value: float,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a finite number (``allow_inf``: or
    +-inf) with ``low <= value <= high`` (bounds optional/open)."""
    span = _interval(low, high, low_open, high_open)
    if not is_real(value):
        raise ConfigError(field, value, f"a number in {span}")
    ok = value == value and (allow_inf or math.isfinite(value))  # rejects NaN (and inf)
    if low is not None:
        ok = ok and (value > low if low_open else value >= low)
    if high is not None:
        ok = ok and (value < high if high_open else value <= high)
    if not ok:
        raise ConfigError(field, value, f"allowed range {span}")


def check_int(field: str, value: object, low: int | None = None, high: int | None = None) -> None:
    """Raise :class:`ConfigError` unless ``value`` is an integer (Python or NumPy, not bool)
    with ``low <= value <= high``."""
    if not isinstance(value, numbers.Integral) or isinstance(value, bool):
        raise ConfigError(field, value, f"an integer in {_interval(low, high, False, False)}")
    check_range(field, int(value), low, high)


def check_options(options: object, allowed: tuple[str, ...]) -> dict[str, Any]:
    """A Gymnasium ``reset(options=...)``: None or a dict whose keys are all in ``allowed``
    (a key this env does not read would be ignored without a word); the dict (empty for
    None), else ConfigError naming ``options`` or ``options.<key>``."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ConfigError("options", type(options).__name__, "None or a dict")
    for key in options:
        if key not in allowed:
            takes = f"one of {', '.join(allowed)}" if allowed else "none: this env takes no options"
            raise ConfigError(f"options.{key}", shown(options[key]), f"a reset option ({takes})")
    return options


def check_bool_fields(obj: Any, prefix: str = "") -> None:
    """Raise :class:`ConfigError` unless every ``bool`` field of the dataclass ``obj`` holds
    True or False (Python or NumPy), not a truthy string, number or None."""
    for f in dataclasses.fields(obj):
        if f.type in ("bool", bool):
            v = getattr(obj, f.name)
            if not (isinstance(v, bool) or type(v).__name__ in ("bool_", "bool")
                    and type(v).__module__ == "numpy"):
                raise ConfigError(prefix + f.name, v, "True or False")


P = TypeVar("P")


def params_or_default(params: P | None, cls: type[P]) -> P:
    """``params``, ``cls()`` for None, or :class:`ConfigError` for anything else."""
    if params is None:
        return cls()
    if not isinstance(params, cls):
        raise ConfigError("params", type(params).__name__, f"{a_(cls.__name__)} or None")
    return params


def a_(name: str) -> str:
    """``name`` with its indefinite article, as a refusal says what is allowed: "a SimConfig",
    "an ObservationParams"."""
    return f"{'an' if name[:1].lower() in 'aeiou' else 'a'} {name}"


def shown(value: object) -> object:
    """``value`` as an error message shows it on one line (an array as a list)."""
    return value.tolist() if isinstance(value, np.ndarray) else value


def number_array(name: str, value: ArrayLike, allowed: str = "an array of numbers",
                 dtype: Any = np.float64) -> NDArray[Any]:
    """``value`` as an array of ``dtype``, or :class:`ConfigError` (``name``, ``allowed``)
    when it does not convert (strings, ragged lists, None inside)."""
    try:
        return np.asarray(value, dtype=dtype)
    except (TypeError, ValueError):
        raise ConfigError(name, value, allowed) from None


def check_finite(*named: tuple[str, ArrayLike], allowed: str = "finite values") -> None:
    """:class:`ConfigError` naming the first of the (name, array) pairs with a NaN or inf."""
    for name, arr in named:
        if not np.isfinite(arr).all():
            raise ConfigError(name, "non-finite", allowed)
