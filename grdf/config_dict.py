"""Frozen parameter dataclasses from plain mappings: the inverse of ``dataclasses.asdict``.

Every configuration in grdf is a frozen dataclass validated at construction, and every result
saves its resolved configuration as JSON (``dataclasses.asdict``).  :func:`from_mapping`
builds the dataclass back from such data, or from a partial dict of the fields to change
(highway-env's ``config={...}``, RLlib's ``env_config``, SB3's ``env_kwargs``):

* keys are field names; a key that is not one is a :class:`~grdf.errors.ConfigError` naming it
  and the fields allowed;
* a field annotated with a dataclass (or ``X | None``) takes a nested mapping, built the same
  way (only the keys given change its defaults);
* a field annotated ``tuple[...]`` takes a list (JSON has no tuples), converted element by
  element;
* every other value goes to the dataclass as it is, whose own checks refuse a bad one.

With ``base`` (an instance of the class), the fields the mapping leaves out are ``base``'s
instead of the class defaults, nested fields too: ``from_mapping(SimConfig, {"traffic":
{"spawn_gap": 20.0}}, base=scenario_config("cut-in"))`` is the cut-in configuration with
that one value changed.

So ``from_mapping(SimConfig, json.loads(cfg.to_json())) == cfg`` for every configuration.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from functools import cache
from typing import Any, TypeVar

from grdf.errors import ConfigError, a_

__all__ = ["config_of", "from_mapping"]

T = TypeVar("T")


@cache
def _hints(cls: type) -> dict[str, Any]:
    """The resolved annotations of ``cls``'s init fields."""
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls) if f.init}


def _convert(hint: Any, value: Any, path: str, base: Any = None) -> Any:
    """``value`` shaped for a field annotated ``hint`` (nested dataclasses, tuples); ``base``:
    the field's current value, the defaults of a nested mapping."""
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(value, Mapping):
            return value
        return from_mapping(hint, value, path, base if isinstance(base, hint) else None)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):  # X | None: the first arm that fits
        if value is None:
            return None
        for arm in args:
            if arm is not type(None):
                converted = _convert(arm, value, path, base)
                if converted is not value:
                    return converted
        return value
    if origin is tuple and isinstance(value, (list, tuple)):
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{path}[{k}]") for k, v in enumerate(value))
        if args and len(args) == len(value):
            return tuple(_convert(a, v, f"{path}[{k}]") for k, (a, v) in enumerate(zip(args, value)))
        return tuple(value)
    return value


def from_mapping(cls: type[T], data: Any, field: str = "config", base: T | None = None) -> T:
    """The dataclass ``cls`` with the fields in ``data`` (a mapping), ``base``'s (or the
    defaults) elsewhere; :class:`ConfigError` naming ``field`` (or ``field.key``) for
    anything else."""
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise TypeError(f"{cls!r} is not a dataclass")
    if not isinstance(data, Mapping):
        raise ConfigError(field, type(data).__name__, f"{a_(cls.__name__)} or a mapping of its fields")
    hints = _hints(cls)
    unknown = [k for k in data if k not in hints]
    if unknown:
        raise ConfigError(f"{field}.{unknown[0]}", data[unknown[0]],
                          f"a field of {cls.__name__}: one of {', '.join(hints)}")
    kept = {} if base is None else {k: getattr(base, k) for k in hints}
    kwargs = {**kept, **{k: _convert(hints[k], v, f"{field}.{k}", kept.get(k))
                         for k, v in data.items()}}
    try:
        return cls(**kwargs)
    except TypeError as exc:  # a field without a default left out
        raise ConfigError(field, sorted(data), f"the fields {cls.__name__} needs ({exc})") from None


def config_of(config: Any, cls: type[T], field: str = "config",
              build: Callable[[type[T], Any, str], T] = from_mapping) -> T:
    """``config`` as a ``cls``: itself if it is one, ``cls()`` for None, else ``build(cls,
    config, field)`` (:func:`from_mapping`: :class:`ConfigError` unless a mapping)."""
    if config is None:
        return cls()
    if isinstance(config, cls):
        return config
    return build(cls, config, field)
