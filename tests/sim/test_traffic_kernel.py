"""grdf.sim.traffic_kernel: the compiled safe-insertion test gives insertion_speed's answer
on lane_members' members, bit for bit, on random lanes (ties, NaN positions, the ramp's
end, blinkers) and at the gap thresholds."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf import jit
from grdf.sim import traffic_kernel as tk
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator


def _simulator(rng: np.random.Generator, blinker: bool) -> Simulator:
    """A cut-in episode (it has a ramp) with its slots' positions and lanes scrambled."""
    import dataclasses

    cfg = scenario_config("cut-in")
    cfg = dataclasses.replace(cfg, drivers=dataclasses.replace(cfg.drivers, blinker=blinker))
    sim = Simulator(cfg)
    sim.reset(int(rng.integers(0, 1000)))
    v = sim.v
    n = v.capacity
    v.x[:] = rng.uniform(float(v.x[sim.platoon[0]]) - 200.0, float(v.x[sim.platoon[0]]) + 300.0, n)
    v.x[rng.random(n) < 0.05] = np.nan
    v.x[rng.random(n) < 0.1] = float(v.x[0])  # ties
    v.yc[:] = rng.choice([0.0, 4.0, 8.0, 12.0], n) + rng.uniform(-3.0, 3.0, n)
    v.target_lane[:] = rng.integers(0, 4, n)
    v.speed[:] = rng.uniform(0.0, 35.0, n)
    return sim


def _both(sim: Simulator, *args: Any, **kwargs: Any) -> tuple[Any, Any]:
    got = sim._insertion_speed(*args, **kwargs)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(jit, "JIT", False)
        want = sim._insertion_speed(*args, **kwargs)
    return got, want


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), lane=st.integers(0, 3), blinker=st.booleans(),
       ramp=st.booleans(), min_gap=st.sampled_from([0.0, 5.0, 10.0, 30.0]))  # fmt: skip
def test_compiled_insertion_equals_numpy(seed: int, lane: int, blinker: bool, ramp: bool,
                                         min_gap: float) -> None:
    assert jit.JIT
    rng = np.random.default_rng(seed)
    sim = _simulator(rng, blinker)
    x = float(rng.choice(sim.v.x[np.isfinite(sim.v.x)])) + float(rng.choice([0.0, 1.0, -40.0]))
    stop = float(rng.choice([np.inf, x + 30.0, x + 2.0]))
    got, want = _both(sim, lane, x, float(rng.uniform(10.0, 35.0)), min_gap, stop,
                      ramp_only=ramp)
    assert (got is None) == (want is None)
    if want is not None:
        assert type(got) is float and np.float64(got).tobytes() == np.float64(want).tobytes()


def test_the_scenes_admit_some_and_refuse_some() -> None:
    results = []
    for seed in range(30):
        rng = np.random.default_rng(seed)
        sim = _simulator(rng, True)
        x = float(sim.v.x[sim.platoon[0]]) + float(rng.uniform(-150.0, 250.0))
        results.append(_both(sim, int(rng.integers(0, 3)), x, 30.0, 5.0)[1])
    assert any(r is None for r in results) and any(r is not None and r > 0 for r in results)


def test_the_plain_python_loop_equals_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("_py_min", "_py_max", "_is_member"):
        fn = getattr(tk, name)
        assert hasattr(fn, "py_func")
        monkeypatch.setattr(tk, name, fn.py_func)
    monkeypatch.setattr(tk, "insertion_loop", tk.insertion_loop.py_func)  # type: ignore[attr-defined]
    for seed in range(10):
        rng = np.random.default_rng(seed)
        sim = _simulator(rng, True)
        x = float(sim.v.x[sim.platoon[0]]) + float(rng.uniform(-150.0, 250.0))
        got, want = _both(sim, int(rng.integers(0, 4)), x, 30.0, 5.0)
        assert got == want


def test_the_first_of_equal_positions_is_the_neighbour() -> None:
    """Members ahead and behind at one position: argmin / argmax take the lowest slot."""
    hits = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        sim = _simulator(rng, False)
        tie = float(sim.v.x[0])
        for x, lane in ((tie - 10.0, k) for k in range(3)):
            got, want = _both(sim, lane, x, 30.0, 0.0)
            assert got == want
            hits += want is not None
        for x, lane in ((tie + 10.0, k) for k in range(3)):
            got, want = _both(sim, lane, x, 30.0, 0.0)
            assert got == want
    assert hits > 0
