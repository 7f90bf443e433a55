"""check_range / check_int: the one place numeric fields are checked (ConfigError, the
field and the allowed range in one line)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from grdf.errors import ConfigError, check_int, check_range


@pytest.mark.parametrize("value", [0.0, 0.5, 1, np.float32(0.25), np.int64(1)])
def test_check_range_accepts_numbers_inside(value: object) -> None:
    check_range("x", value, 0.0, 1.0)  # type: ignore[arg-type]


@pytest.mark.parametrize("value", [-0.1, 1.1, math.nan, math.inf, -math.inf])
def test_check_range_rejects_numbers_outside_or_not_finite(value: float) -> None:
    with pytest.raises(ConfigError, match=r"^x=.* allowed range \[0, 1\]$"):
        check_range("x", value, 0.0, 1.0)


@pytest.mark.parametrize("value", ["1", None, True, [1.0], np.array([1.0]), object()])
def test_check_range_rejects_what_is_not_a_number(value: object) -> None:
    with pytest.raises(ConfigError, match=r"^x=.* a number in \[0, 1\]$"):
        check_range("x", value, 0.0, 1.0)  # type: ignore[arg-type]


def test_allow_inf_lets_infinity_through_but_not_nan() -> None:
    check_range("x", math.inf, 0.0, None, low_open=True, allow_inf=True)
    with pytest.raises(ConfigError):
        check_range("x", math.nan, 0.0, None, allow_inf=True)
    with pytest.raises(ConfigError):  # the bounds still hold
        check_range("x", -math.inf, 0.0, None, allow_inf=True)


@pytest.mark.parametrize("value", [2.5, 2.0, "3", None, True, np.float64(2.0)])
def test_check_int_rejects_what_is_not_an_integer(value: object) -> None:
    with pytest.raises(ConfigError, match=r"^n=.* an integer in \[1, 8\]$"):
        check_int("n", value, 1, 8)


def test_check_int_bounds() -> None:
    check_int("n", np.int64(8), 1, 8)
    with pytest.raises(ConfigError, match=r"allowed range \[1, 8\]"):
        check_int("n", 9, 1, 8)


def test_errors_survive_pickling() -> None:
    """A ConfigError / InputError raised in a worker process reaches the main process whole
    (multiprocessing pickles it)."""
    import pickle

    from grdf.errors import InputError

    e = pickle.loads(pickle.dumps(ConfigError("episodes", -1, "allowed range [1, 10000]")))
    assert isinstance(e, ConfigError) and str(e) == (
        "episodes=-1 is not allowed: allowed range [1, 10000]")
    assert (e.field, e.value, e.allowed) == ("episodes", -1, "allowed range [1, 10000]")
    f = pickle.loads(pickle.dumps(InputError("out", "out/config.json is damaged: remove it")))
    assert isinstance(f, InputError) and str(f) == "out/config.json is damaged: remove it"
    assert f.field == "out"


@pytest.mark.parametrize("make", [
    lambda: __import__("grdf.sim.config", fromlist=["RoadConfig"]).RoadConfig(ramp="no"),
    lambda: __import__("grdf.sim.config", fromlist=["DriverModel"]).DriverModel(blinker=1),
    lambda: __import__("grdf.sim.config", fromlist=["SimConfig"]).SimConfig(
        stop_on_platoon_collision=None),
    lambda: __import__("grdf.pdi.graph", fromlist=["PDIParams"]).PDIParams(
        through_members="yes"),
    lambda: __import__("grdf.game.lower_layer", fromlist=["GameParams"]).GameParams(
        follow_non_members=0),
])
def test_bool_fields_take_only_true_or_false(make: Any) -> None:
    """A truthy string, a number or None in a bool field was taken as True / False."""
    with pytest.raises(ConfigError, match=r"is not allowed: True or False$"):
        make()


def test_bool_fields_accept_numpy_bools() -> None:
    from grdf.sim.config import RoadConfig

    assert RoadConfig(ramp=np.bool_(True)).ramp  # type: ignore[arg-type]


def test_number_array_check_finite_and_shown() -> None:
    """The shared array checks: conversion errors and NaN/inf become ConfigErrors naming
    the argument; arrays show as lists in a message."""
    from grdf.errors import check_finite, number_array, shown

    assert number_array("x", [1, 2]).dtype == np.float64
    with pytest.raises(ConfigError, match=r"^x=\['a'\] is not allowed: an array of numbers$"):
        number_array("x", ["a"])
    check_finite(("a", np.zeros(3)), ("b", np.ones(2)))
    with pytest.raises(ConfigError, match=r"^b='non-finite' is not allowed: finite positions$"):
        check_finite(("a", np.zeros(3)), ("b", np.array([1.0, np.nan])), allowed="finite positions")
    assert shown(np.array([1, 2])) == [1, 2] and shown(3) == 3


def test_refusals_name_the_type_with_its_article() -> None:
    from grdf.errors import a_
    from grdf.rl import ReorgEnvConfig

    assert (a_("SimConfig"), a_("ObservationParams"), a_("int")) == (
        "a SimConfig", "an ObservationParams", "an int")
    with pytest.raises(ConfigError, match="not allowed: an ObservationParams$"):
        ReorgEnvConfig(observation=3)  # type: ignore[arg-type]
