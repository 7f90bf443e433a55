"""benchmarks/step_split.py: its timed parts leave the loop's episodes unchanged, do not
overlap (they add up to at most the total) and are all undone after the block."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np

from grdf.rl.reorg_env import PlatoonReorgVectorEnv, ReorgEnvConfig

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "step_split.py"
CONFIG = ReorgEnvConfig(scenario="hard-brake", duration=3.0)


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("step_split", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(steps: int) -> list[tuple[np.ndarray, np.ndarray]]:
    env = PlatoonReorgVectorEnv(2, CONFIG)
    env.reset(seed=3)
    rng = np.random.default_rng(1)
    out = []
    for _ in range(steps):
        obs, rew, *_ = env.step(rng.integers(0, 4, 2))
        out.append((obs, rew))
    return out


def test_timed_parts_change_no_episode_and_are_undone() -> None:
    mod = _script()
    originals = [(owner, name, owner.__dict__[name]) for owner, name, _ in mod.PARTS]
    plain = _run(8)
    with mod.timed_parts() as acc:
        timed = _run(8)
        assert all(owner.__dict__[name] is not f for owner, name, f in originals)
    assert all(owner.__dict__[name] is f for owner, name, f in originals)
    for (o1, r1), (o2, r2) in zip(plain, timed):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
    assert set(acc) == {part for _, _, part in mod.PARTS} and min(acc.values()) > 0.0


def test_the_parts_do_not_overlap() -> None:
    total, parts = _script().split(2, 6, 1, CONFIG, 3)
    assert total > 0.0 and parts["rest"] >= 0.0  # overlapping parts would count time twice
    assert abs(sum(parts.values()) - total) < 1e-9
