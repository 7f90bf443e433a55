"""grdf.libm against the C library itself (ctypes): the same doubles on every CPU."""

from __future__ import annotations

import ast
import ctypes
import ctypes.util
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf import jit, libm

LIBM = ctypes.CDLL(ctypes.util.find_library("m"))
NAMES = {"power": ("pow", 2), "exp": ("exp", 1), "log": ("log", 1), "tan": ("tan", 1),
         "arcsin": ("asin", 1), "arctan": ("atan", 1), "arctan2": ("atan2", 2),
         "tanh": ("tanh", 1)}


def _c(name: str) -> ctypes._CFuncPtr:  # type: ignore[name-defined]
    """The C library's function behind ``libm.<name>``."""
    c_name, nargs = NAMES[name]
    fn = getattr(LIBM, c_name)
    fn.restype, fn.argtypes = ctypes.c_double, [ctypes.c_double] * nargs
    return fn


def _arguments(name: str, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Arguments in the function's domain, over several scales, with signed zeros."""
    scale = 10.0 ** rng.uniform(-6, 2.5, n)
    x = rng.choice([-1.0, 1.0], n) * scale
    x[:2] = (0.0, -0.0)
    if name == "arcsin":
        return [np.clip(x / 300.0, -1.0, 1.0)]
    if name in ("log", "power"):
        x = np.abs(x)
    if name == "exp":
        x = np.clip(x, -700.0, 700.0)
    if name == "arctan2":
        return [x, rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-6, 2.5, n)]
    if name == "power":
        y = rng.uniform(-4.0, 6.0, n)
        y[::2] = np.round(y[::2])  # integer exponents too
        return [x, y]
    return [x]


def test_every_function_is_the_c_librarys_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    assert set(NAMES) | {"array_power"} == set(libm.__all__)
    for name in NAMES:
        args = _arguments(name, rng, 20_000)
        with np.errstate(divide="ignore"):  # log(0) = -inf
            got = getattr(libm, name)(*args)
        want = np.array([_c(name)(*(float(a) for a in row)) for row in zip(*args)])
        assert got.dtype == np.float64
        assert got.tobytes() == want.tobytes(), name


@settings(max_examples=200, deadline=None)
@given(x=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e3, max_value=1e3),
       y=st.floats(allow_nan=False, allow_infinity=False, min_value=-8.0, max_value=8.0))
def test_power_and_tan_of_any_double(x: float, y: float) -> None:
    base = abs(x)
    with np.errstate(all="ignore"):
        assert libm.power(np.array([base]), y)[0] == pytest.approx(_c("power")(base, y),
                                                                   rel=0, abs=0, nan_ok=True)
    assert float(libm.tan(x)).hex() == _c("tan")(x).hex()


def test_broadcasting_scalars_integers_and_out_as_numpy() -> None:
    a = np.arange(6.0).reshape(2, 3)
    assert libm.power(a, np.array([[2.0], [3.0]])).shape == (2, 3)
    assert libm.power(np.arange(4), 3).tolist() == [0.0, 1.0, 8.0, 27.0]  # ints -> float64
    assert isinstance(libm.exp(0.0), np.floating) and float(libm.exp(0.0)) == 1.0
    out = np.empty(3)
    assert libm.tanh(np.zeros(3), out=out) is out
    with np.errstate(all="ignore"):  # outside the domain: NaN and infinities as NumPy's
        got = libm.log(np.array([-1.0, 0.0, np.inf, np.nan]))
        assert np.array_equal(got, np.log(np.array([-1.0, 0.0, np.inf, np.nan])), equal_nan=True)
        assert np.isnan(libm.arcsin(np.array([1.5])))[0]
        assert libm.exp(np.array([1000.0]))[0] == np.inf


@pytest.mark.skipif(not jit.JIT, reason="numba builds the C library's ufuncs")
def test_the_ufuncs_are_numbas_not_numpys() -> None:
    for name in NAMES:
        assert libm.ufunc(name) is not getattr(np, name)


def test_array_power_is_the_operator_where_numpy_is_exact_and_pow_elsewhere() -> None:
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 40.0, 5000)
    for y in (0, 1, -1, 0.5, 2, 2.0):  # NumPy's fast paths: the very operator
        assert libm.array_power(x, y).tobytes() == (x**y).tobytes()
    for y in (3, 4.0, 5, 0.37, -2.5):  # the C library's pow
        want = np.array([_c("power")(float(v), float(y)) for v in x])
        assert libm.array_power(x, y).tobytes() == want.tobytes()
    assert libm.array_power(3.0, 3) == 27.0 and isinstance(libm.array_power(3.0, 3), float)
    t = np.array(1.7)  # a 0-d array is an array
    assert float(libm.array_power(t, 5)).hex() == _c("power")(1.7, 5.0).hex()


ROOT = Path(__file__).resolve().parents[1] / "grdf"
# where NumPy's own function stays, and why
NUMPY_KEPT = {"libm.py": "the fallback without numba",
              "rl/policy.py": "the MLP's float32 tanh, compared with torch's, not with a loop"}


def _numpy_calls(tree: ast.AST) -> list[str]:
    """The ``np.<f>`` / ``numpy.<f>`` of grdf.libm's functions that a module names."""
    return [n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)
            and isinstance(n.value, ast.Name) and n.value.id in ("np", "numpy")
            and n.attr in NAMES]  # fmt: skip


def test_no_numpy_step_uses_numpys_own_simd_functions() -> None:
    """A NumPy step with np.exp & co. would give other doubles on an AVX-512 CPU."""
    assert _numpy_calls(ast.parse("y = np.exp(x) + numpy.arctan2(a, b) + np.sin(x)")) == [
        "exp", "arctan2"]
    found = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        calls = _numpy_calls(ast.parse(path.read_text()))
        if calls and rel not in NUMPY_KEPT:
            found[rel] = calls
    assert found == {}
