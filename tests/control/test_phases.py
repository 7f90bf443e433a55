"""The execution layer's phases (requests -> one planner call for many controllers -> plans
-> tracking) against each controller's own ``act``, and ``plan_together`` against ``plan``."""

from __future__ import annotations

import numpy as np

from grdf.control import ExecutionController
from grdf.control.platoon import plan_together, track_together
from grdf.planning import LatticeParams, PlanResult, plan
from grdf.sim.batch import SimulatorBatch
from grdf.sim.scenarios import scenario_config

STEPS = 24  # [steps] 8 replans (every 3 steps) and two decision changes


def _assert_identical(got: PlanResult, want: PlanResult) -> None:
    """Every field equal, arrays with the same dtype, shape and bits."""
    for name, a, b in zip(want._fields, got, want):
        if isinstance(b, np.ndarray):
            assert isinstance(a, np.ndarray), name
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
        else:
            assert type(a) is type(b) and a == b, name


def _decide(ctrls: list[ExecutionController], step: int, lanes: int) -> None:
    """At step 4 the leaders aim one lane left (where there is one), at 13 back: the
    controllers replan off their period (decisions changed)."""
    if step not in (4, 13):
        return
    for c in ctrls:
        n = c._targets.size
        shift = -1 if step == 4 else 1
        lanes_now = np.clip(c._targets + shift * (np.arange(n) == 0), 0, lanes - 1)
        c.set_decisions(lanes_now, c._reference)


def _run(scenario: str, phased: bool) -> tuple[list[np.ndarray], int]:
    """Three episodes of one batch driven STEPS steps; each controller by its ``act`` or
    all by the phases with one ``plan_together`` per step.  Returns the commands of every
    step and how many planner calls held requests of more than one controller."""
    cfg = scenario_config(scenario, duration=10.0)
    batch = SimulatorBatch(cfg, 3)
    inputs = batch.reset([11, 12, 13])
    ctrls = [ExecutionController() for _ in inputs]
    for c, inp in zip(ctrls, inputs):
        c.reset(inp, np.random.default_rng(0))
    out: list[np.ndarray] = []
    shared = 0
    for step in range(STEPS):
        _decide(ctrls, step, cfg.road.lanes_count)
        if phased:
            reqs = [c.plan_requests(inp) for c, inp in zip(ctrls, inputs)]
            jobs = [(r, c.lattice) for c, r in zip(ctrls, reqs) if r is not None]
            shared += len(jobs) > 1
            plans = iter(plan_together(jobs))
            for c, inp, r in zip(ctrls, inputs, reqs):
                if r is not None:
                    c.take_plans(inp, next(plans))
            cmds = [c.track(inp) for c, inp in zip(ctrls, inputs)]
        else:
            cmds = [c.act(inp) for c, inp in zip(ctrls, inputs)]
        out.extend(np.concatenate(c) for c in cmds)
        batch.step_driven([(a, s, None) for a, s in cmds])
        inputs = batch.control_inputs()
    return out, shared


def test_phases_over_several_controllers_equal_each_act_bit_for_bit() -> None:
    for scenario in ("cut-in", "hard-brake"):
        alone, _ = _run(scenario, phased=False)
        together, shared = _run(scenario, phased=True)
        assert shared >= STEPS // 3  # the planner calls really held several scenes
        assert len(alone) == len(together) == 3 * STEPS
        for a, b in zip(alone, together):
            assert a.tobytes() == b.tobytes()


def test_plan_together_equals_plan_per_request_and_groups_by_parameters() -> None:
    # the CAVs' requests of four cut-in scenes, planned with two parameter sets
    cfg = scenario_config("cut-in")
    inputs = SimulatorBatch(cfg, 4).reset([0, 1, 2, 3])
    ctrl = ExecutionController()
    p1, p2 = LatticeParams(), LatticeParams(lateral_offsets=(-0.5, 0.0, 0.5), w_headway=0.0)
    jobs = []
    for inp, p in zip(inputs, (p1, p2, p1, p1)):
        ctrl.reset(inp, np.random.default_rng(0))
        jobs.append((ctrl.requests(inp), p))
    jobs.insert(2, ([], p2))
    got = plan_together(jobs)
    assert [len(g) for g in got] == [3, 3, 0, 3, 3]
    for (reqs, p), plans in zip(jobs, got):
        for req, res in zip(reqs, plans):
            _assert_identical(res, plan(*req, p))
    assert plan_together([]) == []


def test_track_together_equals_each_track_and_keeps_each_state() -> None:
    # after a common start, the controllers' plans are of different ages (one replanned
    # off period) and one follows nobody: each controller's track alone is the reference
    cfg = scenario_config("hard-brake", duration=10.0)
    batch = SimulatorBatch(cfg, 3)
    inputs = batch.reset([3, 4, 5])
    pairs = []
    for inp in inputs:
        a, b = ExecutionController(), ExecutionController()
        for c in (a, b):
            c.reset(inp, np.random.default_rng(0))
            c.act(inp)
        pairs.append((a, b))
    for step in range(1, 10):
        inputs = batch.control_inputs()
        if step == 5:  # (inp.step 4: off the 3-step period)
            for c in pairs[1]:
                c.set_decisions(c._targets, [-1] * c._targets.size)
        for (a, b), inp in zip(pairs, inputs):
            for c in (a, b):
                if c.needs_plan(inp):
                    c._replan(inp)
        # (pairs[k][0] is driven alone, pairs[k][1] together with the others)
        got = track_together([b for _, b in pairs], inputs)
        want = [a.track(inp) for (a, _), inp in zip(pairs, inputs)]
        for (ga, gs), (wa, ws), (a, b) in zip(got, want, pairs):
            assert ga.tobytes() == wa.tobytes() and gs.tobytes() == ws.tobytes()
            assert b._speed_int.tobytes() == a._speed_int.tobytes()
            assert b._pid_int.tobytes() == a._pid_int.tobytes()
        batch.step_driven([(wa, ws, None) for wa, ws in want])


def test_surroundings_of_equals_surroundings_per_vehicle() -> None:
    from grdf.control import surroundings
    from grdf.control.platoon import surroundings_of

    inp = SimulatorBatch(scenario_config("cut-in"), 1).reset([7])[0]
    egos = np.concatenate([inp.platoon, np.flatnonzero(inp.active)[:5]])
    for rng_m in (40.0, 120.0):
        for ego, got in zip(egos.tolist(), surroundings_of(inp, egos, rng_m)):
            want = surroundings(inp, ego, rng_m)
            assert got.x.size == want.x.size > 0
            for a, b in zip(got, want):
                assert a is not None and b is not None
                assert a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_take_plans_with_stacked_profiles_tracks_as_without() -> None:
    from grdf.control.platoon import PLAN_PROFILES, plan_arrays

    inputs = SimulatorBatch(scenario_config("cut-in"), 2).reset([1, 2])
    ctrls = [ExecutionController() for _ in range(3)]
    for c in ctrls:
        c.reset(inputs[1], np.random.default_rng(0))
        if c is not ctrls[0]:  # scene 1's leader changes lane: its plans differ from scene 0's
            c.set_decisions(c._targets - (np.arange(c._targets.size) == 0), c._reference)
    jobs = [(ctrls[0].requests(inputs[0]), ctrls[0].lattice),
            (ctrls[1].requests(inputs[1]), ctrls[1].lattice)]  # fmt: skip
    planned = plan_together(jobs)
    both = plan_arrays(planned[0] + planned[1])  # stacked over the two scenes
    for k in PLAN_PROFILES:
        assert both[k].shape == (6, planned[0][0].t.size)
        assert both[k][4].tobytes() == getattr(planned[1][1], k).tobytes()
    ctrls[1].take_plans(inputs[1], planned[1], {k: a[3:] for k, a in both.items()})
    ctrls[2].take_plans(inputs[1], planned[1])
    for k in PLAN_PROFILES:  # the profiles of its own CAVs, in order
        assert ctrls[1]._plan_arr[k].tobytes() == ctrls[2]._plan_arr[k].tobytes()
    (a1, s1), (a2, s2) = (c.track(inputs[1]) for c in ctrls[1:])
    assert a1.tobytes() == a2.tobytes() and s1.tobytes() == s2.tobytes()
