"""act_together (one planner call and one tracking call per simulation step for a batch of
episodes) against every controller's own ``act``: the same episodes bit for bit."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

import grdf.control.platoon as platoon
from grdf.baselines.registry import make_controller
from grdf.control.together import PhasedController, act_together
from grdf.sim.batch import SimulatorBatch
from grdf.sim.episode import act_each, run_batch
from grdf.sim.interface import ControlInput, PlatoonController
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config

SEEDS = (0, 3, 5)


def _digests(methods: Sequence[str], scenario: str, together: bool) -> list[str]:
    cfg = scenario_config(scenario, duration=4.0)
    ctrls: list[PlatoonController] = [
        ReferenceController() if m == "reference" else make_controller(m, cfg) for m in methods]
    logs = run_batch(SimulatorBatch(cfg, len(ctrls)), ctrls, list(SEEDS[: len(ctrls)]),
                     act_all=act_together if together else act_each)
    return [log.digest() for log in logs]


@pytest.mark.parametrize(("methods", "scenario"), [
    (("keep-lane",) * 3, "cut-in"),
    (("suplc",) * 3, "cut-in"),
    (("grdf-gt",) * 3, "hard-brake"),
    (("grdf", "reference", "keep-lane"), "cut-in"),  # mixed, one without phases
])
def test_act_together_gives_each_controllers_own_episode(methods: tuple[str, ...],
                                                        scenario: str) -> None:
    assert _digests(methods, scenario, True) == _digests(methods, scenario, False)


def test_one_planner_call_per_step_for_the_batch(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    real = platoon.plan_batch

    def counted(requests, params=None):  # type: ignore[no-untyped-def]
        calls.append(len(requests))
        return real(requests, params)

    monkeypatch.setattr(platoon, "plan_batch", counted)
    cfg = scenario_config("cut-in", duration=1.0)
    ctrls = [make_controller("keep-lane", cfg) for _ in range(4)]
    inputs: list[ControlInput] = SimulatorBatch(cfg, 4).reset([0, 1, 2, 3])
    for c, inp in zip(ctrls, inputs):
        c.reset(inp, np.random.default_rng(0))
    out = act_together(ctrls, inputs)
    n = cfg.platoon.size
    assert calls == [4 * n]  # all four platoons' CAVs in one call
    assert [a.shape for a, _ in out] == [(n,)] * 4
    assert all(isinstance(c, PhasedController) for c in ctrls)
    assert not isinstance(ReferenceController(), PhasedController)
