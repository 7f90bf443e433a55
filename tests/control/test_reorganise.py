"""The reorganising controller (source -> lower layer -> execution layer) in the simulator."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.baselines.registry import make_controller, method_names
from grdf.control.reorganise import ReorganisingController, ReorganisingParams
from grdf.errors import ConfigError
from grdf.game import make_lower_layer
from grdf.sim.episode import run_episode
from grdf.sim.interface import ControlInput
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator


class FixedSource:
    """A configuration source that always asks for the same configuration."""

    def __init__(self, index: int) -> None:
        self.index = index
        self.calls: list[int] = []

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        self.calls = []

    def configuration(self, inp: ControlInput) -> int:
        self.calls.append(int(inp.step))
        return self.index


def test_periods_records_and_determinism() -> None:
    cfg = scenario_config("hard-brake")
    logs, records = [], []
    for _ in range(2):
        src = FixedSource(3)
        ctrl = ReorganisingController(src, make_lower_layer("grdf", cfg),
                                      params=ReorganisingParams(configure_every=6, decide_every=3))
        logs.append(run_episode(Simulator(cfg), ctrl, seed=4, max_steps=60))
        records.append(ctrl.decisions)
        assert src.calls == list(range(0, 60, 6))
    d = records[0]
    assert [r.step for r in d] == list(range(0, 60, 3))
    assert all(r.configuration == 3 and r.name == "(0)(1)(2)" for r in d)
    assert {r.phase for r in d} <= {"split", "hold", "merge"}
    assert d[0].phase == "split"  # one platoon on the road, three sub-platoons asked for
    assert logs[0].digest() == logs[1].digest() and records[0] == records[1]


def test_registry_methods_run_and_expose_target_lanes() -> None:
    cfg = scenario_config("cut-in")
    for name in ("game-split", "game-split-gt", "rrl-split", "game-one"):
        assert name in method_names()
        ctrl = make_controller(name, cfg)
        assert isinstance(ctrl, ReorganisingController) and ctrl.name == name
        log = run_episode(Simulator(cfg), ctrl, seed=1, max_steps=15)
        assert log.controller == name
        assert ctrl.target_lanes.shape == (cfg.platoon.size,)
        assert len(ctrl.decisions) == 5
        if name == "game-one":
            assert {r.configuration for r in ctrl.decisions} == {0}


def test_bad_periods_and_kinds() -> None:
    with pytest.raises(ConfigError, match="decide_every"):
        ReorganisingParams(decide_every=0)
    with pytest.raises(ConfigError, match="kind"):
        make_lower_layer("grdf-x", scenario_config("free"))
