"""grdf.control.tracking_kernel: the compiled tracking step gives the NumPy steps' doubles,
bit for bit, on scenes of the simulator perturbed over the ranges the loop can meet
(emergency stops, held plans, standstill, signed zeros, plans past their horizon, both
feed-forward modes); and the element rules it copies are NumPy's own."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf import jit
from grdf.control import ExecutionController
from grdf.control import platoon as pl
from grdf.control import tracking_kernel as tk
from grdf.control.platoon import ExecutionParams
from grdf.sim.batch import SimulatorBatch
from grdf.sim.scenarios import scenario_config

SCENES: dict[tuple[str, str], Any] = {}


def _controllers(scenario: str, feedforward: str) -> tuple[list[ExecutionController], list[Any]]:
    """Three episodes driven 7 steps by their controllers (plans of age 1, kept cached)."""
    key = (scenario, feedforward)
    if key not in SCENES:
        batch = SimulatorBatch(scenario_config(scenario, duration=10.0), 3)
        inputs = batch.reset([1, 2, 3])
        ctrls = [ExecutionController(ExecutionParams(feedforward=feedforward)) for _ in inputs]
        for c, inp in zip(ctrls, inputs):
            c.reset(inp, np.random.default_rng(0))
        for _ in range(7):
            cmds = [c.act(inp) for c, inp in zip(ctrls, inputs)]
            batch.step_driven([(a, s, None) for a, s in cmds])
            inputs = batch.control_inputs()
        SCENES[key] = (ctrls, inputs)
    return SCENES[key]


def _pick(rng: np.random.Generator, a: np.ndarray, values: list[float]) -> np.ndarray:
    """``a`` with about a third of its entries replaced by one of ``values`` each."""
    out = np.array(a, dtype=float)
    hit = rng.random(out.shape) < 0.35
    out[hit] = rng.choice(np.array(values), int(hit.sum()))
    return out


def _perturbed(seed: int, scenario: str, feedforward: str) -> tuple[Any, ...]:
    """The rows of one tracking step, with states, plans, times and flags perturbed."""
    ctrls, inputs = _controllers(scenario, feedforward)
    rng = np.random.default_rng(seed)
    g = pl._gather(ctrls, inputs)
    v = dict(g.cat)
    v["speed"] = _pick(rng, v["speed"], [0.0, -0.0, 0.3, 1e-4, 1.0])
    v["heading"] = _pick(rng, v["heading"], [0.0, -0.0, 0.5, -0.5, 3.0])
    v["accel"] = _pick(rng, v["accel"], [0.0, -0.0, -12.0, 6.0, -6.0 - 1e-9])
    v["steering"] = _pick(rng, v["steering"], [0.0, -0.0, 0.5, -1 / 15])
    pa = {k: np.concatenate([c._plan_arr[k] for c in ctrls]) for k in pl.PLAN_PROFILES}
    for k in pa:
        pa[k] = _pick(rng, pa[k], [0.0, -0.0, 1e-3, -1e-3, 1.0])
    r = rng.permutation(g.r) if rng.random() < 0.3 else g.r  # references anywhere
    tau = _pick(rng, g.tau, [0.0, 0.1, 5.0, 1e3])
    valid = g.valid & (r != g.plat) & (rng.random(g.valid.size) < 0.8)  # (as _gather's)
    g = g._replace(cat=v, r=r, tau=tau, valid=valid)
    n = g.plat.size
    held = pl._Held(rng.random(n) < 0.3, _pick(rng, rng.normal(0, 2, n), [0.0, -0.0, 5.0]),
                    _pick(rng, rng.normal(0, 1, n), [0.0, -0.0, 2.0]), rng.random(n) < 0.6)
    return ctrls[0], float(inputs[0].dt), g, pa, held


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), scenario=st.sampled_from(["cut-in", "hard-brake"]),
       feedforward=st.sampled_from(["command", "measured"]))  # fmt: skip
def test_compiled_tracking_equals_numpy_bit_for_bit(seed: int, scenario: str,
                                                    feedforward: str) -> None:
    assert jit.JIT  # numba is a dependency: the compiled loop against NumPy
    args = _perturbed(seed, scenario, feedforward)
    got = pl._track_compiled(*args)
    want = pl._track_numpy(*args)
    for name, a, b in zip(("accel", "steering", "speed_int", "pid_int"), got, want):
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert a.tobytes() == b.tobytes(), (name, a, b)


def test_the_perturbations_reach_every_branch() -> None:
    """Across the examples' seeds the rows take both sides of the branches the loop has."""
    seen: dict[str, set[bool]] = {k: set() for k in ("hold", "valid", "emergency", "hard")}
    for seed in range(30):
        c0, dt, g, pa, held = _perturbed(seed, "hard-brake", "command")
        v_hold = pl._interp_rows(pa["s_d"], c0._plan_t, g.tau + dt) <= 1e-3
        seen["hold"] |= set(v_hold.tolist())
        seen["valid"] |= set(g.valid.tolist())
        seen["emergency"] |= set(held.emergency.tolist())
        seen["hard"] |= set((g.cat["accel"][g.r] < -6.0 - 1e-9).tolist())
    assert all(s == {False, True} for s in seen.values()), seen


def test_on_the_loops_own_rows_the_two_paths_agree_unperturbed() -> None:
    for scenario in ("cut-in", "hard-brake"):
        ctrls, inputs = _controllers(scenario, "command")
        g = pl._gather(ctrls, inputs)
        pa = {k: np.concatenate([c._plan_arr[k] for c in ctrls]) for k in pl.PLAN_PROFILES}
        held = pl._Held(*(np.concatenate([getattr(c, f) for c in ctrls])
                          for f in ("_emergency", "_speed_int", "_pid_int", "_follow_ok")))
        args = (ctrls[0], float(inputs[0].dt), g, pa, held)
        for a, b in zip(pl._track_compiled(*args), pl._track_numpy(*args)):
            assert a.tobytes() == b.tobytes()


def _plain(fn: Any) -> Any:
    """The Python function behind a numba dispatcher (numba is a dependency)."""
    assert hasattr(fn, "py_func")
    return fn.py_func


def test_the_plain_python_loop_equals_numpy() -> None:
    """The kernel's source itself (not its compiled code) against the NumPy steps."""
    args = _perturbed(7, "hard-brake", "command")
    c0, dt, g, pa, held = args
    c = pl._kernel_constants(c0.params, c0.lqr, c0._lqr_hard, c0.pid, dt,
                             float(c0._plan_t[1] - c0._plan_t[0]))
    plain = {name: _plain(getattr(tk, name)) for name in
             ("_maximum", "_minimum", "_clip_scalar", "_clip_array", "_interp", "_limits",
              "_limited", "_steering", "_reference_rows")}
    with pytest.MonkeyPatch.context() as mp:
        for name, fn in plain.items():
            mp.setattr(tk, name, fn)
        out = _plain(tk.track_rows)(
            tuple(pa[k] for k in pl.PLAN_PROFILES),
            tuple(np.asarray(g.cat[k], dtype=float)
                  for k in ("x", "y", "heading", "speed", "accel", "steering")),
            g.plat, g.r, (g.valid, held.emergency, held.follow_ok), g.tau,
            held.speed_int, held.pid_int, c0._n, c)
    for a, b in zip(out, pl._track_numpy(*args)):
        assert a.tobytes() == b.tobytes()


def test_without_numba_the_numpy_steps_run(monkeypatch: pytest.MonkeyPatch) -> None:
    ctrls, inputs = _controllers("cut-in", "measured")
    saved = [(c._speed_int, c._pid_int) for c in ctrls]  # (the cached scene stays as it was)
    want = pl._track_group(ctrls, inputs)
    for c, (s, p) in zip(ctrls, saved):
        c._speed_int, c._pid_int = s, p
    calls: list[str] = []
    numpy_steps = pl._track_numpy

    def numpy_called(*args: Any) -> tuple[np.ndarray, ...]:
        calls.append("numpy")
        return numpy_steps(*args)

    monkeypatch.setattr(pl, "_track_numpy", numpy_called)
    monkeypatch.setattr(jit, "JIT", False)
    got = pl._track_group(ctrls, inputs)
    for c, (s, p) in zip(ctrls, saved):
        c._speed_int, c._pid_int = s, p
    assert calls == ["numpy"]
    for (ga, gs), (wa, ws) in zip(got, want):
        assert ga.tobytes() == wa.tobytes() and gs.tobytes() == ws.tobytes()
