"""The execution layer in the real simulator (regression: it must not stop the platoon).

With the default decisions (keep lane, follow the predecessor) the platoon driven by
:class:`ExecutionController` must keep up with the reference keep-lane CACC controller
on the same seeds, and the planner must rarely fall back to its emergency trajectory:
a planner that treats vehicles in the neighbouring lanes, vehicles behind or slow
traffic ahead as unavoidable obstacles brakes the platoon to a standstill instead.
"""

from __future__ import annotations

import numpy as np
import pytest

from grdf.control import ExecutionController
from grdf.planning import LatticeParams
from grdf.sim.episode import run_episode
from grdf.sim.interface import ControlInput, PlatoonController
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator

DURATION = 15.0  # [s] short episodes (the whole file runs in a few seconds)
SEEDS = (0, 1, 2, 3)
# REGRESSION PIN (measured, not derived): mean platoon speed of the execution layer over
# that of the reference CACC controller, seeds 0-3.  Measured 0.89 (cut-in) and 1.06
# (free) before issue 9's traffic; a planner that treats neighbours, followers or slow
# traffic ahead as unavoidable obstacles stops the platoon (ratio near 0).
MIN_SPEED_RATIO = 0.8  # [-]
# REGRESSION PIN (measured, not derived): emergency plans per planning call.  In cut-in an
# emergency plan is often the right answer (a forced cut-in just ahead leaves no candidate
# free of collision): measured over seeds 0-19 (15 s, issue 9's traffic) 4.7 % (0-30 per
# episode), 6.7 % on seeds 0-3; free: 0.1 % on seeds 0-3.
MAX_EMERGENCY_SHARE = {"cut-in": 0.08, "free": 0.02}  # [-]
# Physics bound: the planner checks collisions with boxes inflated by margin_lat across the
# road, so a CAV's lateral tracking error must stay within it once its plan has reached the
# lane centre (every lateral candidate does so by the longest horizon).
LAT = LatticeParams()
TRACKING_TOL = LAT.margin_lat  # [m]


class CountingController(ExecutionController):
    """ExecutionController that counts its planning calls and emergency plans."""

    def __init__(self) -> None:
        super().__init__()
        self.n_plans = 0
        self.n_emergency = 0

    def _replan(self, inp: ControlInput) -> None:
        super()._replan(inp)
        self.n_plans += len(self.plans)
        self.n_emergency += sum(p.emergency for p in self.plans)


def _mean_platoon_speed(scenario: str, seed: int, controller: PlatoonController) -> float:
    log = run_episode(Simulator(scenario_config(scenario, duration=DURATION)), controller, seed)
    return float(np.mean(log.platoon_series("speed")))


# free is the slow one (~9 s, the planner replans more often in flowing traffic)
@pytest.mark.parametrize("scenario", ["cut-in", pytest.param("free", marks=pytest.mark.slow)])
def test_keeps_up_with_the_reference_controller(scenario: str) -> None:
    # Compared over the seeds together: a single episode can end early in a crash that a
    # forced cut-in made unavoidable for one controller and not the other.
    n_plans = n_emergency = 0
    v_exec, v_ref = [], []
    for seed in SEEDS:
        ctrl = CountingController()
        v_exec.append(_mean_platoon_speed(scenario, seed, ctrl))
        v_ref.append(_mean_platoon_speed(scenario, seed, ReferenceController()))
        n_plans += ctrl.n_plans
        n_emergency += ctrl.n_emergency
    assert np.mean(v_exec) >= MIN_SPEED_RATIO * np.mean(v_ref), (scenario, v_exec, v_ref)
    assert n_plans > 0
    assert n_emergency / n_plans <= MAX_EMERGENCY_SHARE[scenario], (n_emergency, n_plans)


def test_lane_change_in_traffic() -> None:
    # free scenario, seed 4: lane 0 has room; all three CAVs move there, follow-the-leader
    cfg = scenario_config("free", duration=DURATION)
    sim = Simulator(cfg)
    inp = sim.reset(4)
    ctrl = ExecutionController()
    ctrl.reset(inp, np.random.default_rng(0))
    pl = inp.platoon
    k_decide = int(round(3.0 / cfg.dt))
    k_done = k_decide + int(round(LAT.t_max / cfg.dt))  # the longest horizon after it
    for k in range(cfg.steps):
        if k == k_decide:
            ctrl.set_decisions(np.zeros(pl.size, dtype=int), np.concatenate([[-1], pl[:-1]]))
        accel, steer = ctrl.act(inp)
        info = sim.step(accel, steer)
        inp = sim.control_input()
        assert not info.platoon_collision, info.events
        if k >= k_done:  # lane 0's centre is y = 0; measured max |y| 0.0075 m
            assert np.all(np.abs(inp.y[pl]) < TRACKING_TOL), (inp.time, inp.y[pl])
    # REGRESSION PIN: the platoon kept moving (the planner used to brake it to a stop in
    # lane changes); measured 22.6 m/s, behind a car at 22.9 m/s in lane 0
    assert np.all(inp.speed[pl] > 15.0)


def test_lane_change_while_braking_does_not_overshoot_to_the_road_edge() -> None:
    # free, seed 4, decision at t = 0: the leader changes into lane 0 (the leftmost) while
    # closing on a slower car there.  Without the overshoot cost it chose 8 s lateral
    # profiles that carried it 1.0-1.2 m past the lane centre, to the road's edge.
    cfg = scenario_config("free", duration=12.0)
    sim = Simulator(cfg)
    inp = sim.reset(4)
    ctrl = ExecutionController()
    ctrl.reset(inp, np.random.default_rng(0))
    pl = inp.platoon
    ctrl.set_decisions(np.zeros(pl.size, dtype=int), np.concatenate([[-1], pl[:-1]]))
    ys: list[np.ndarray] = []
    for _ in range(cfg.steps):
        accel, steer = ctrl.act(inp)
        assert not sim.step(accel, steer).platoon_collision
        inp = sim.control_input()
        ys.append(inp.y[pl].copy())
    y = np.array(ys)
    # Physics bound: the body (width w) keeps the planner's lateral margin to the road's left
    # edge at y = -lane_width / 2.  Measured min y -0.28 m; without the overshoot cost the
    # leader went to -1.2 m, its body 0.2 m over the edge.
    w = cfg.platoon.width
    assert y.min() - 0.5 * w > -0.5 * cfg.road.lane_width + LAT.margin_lat, y.min()
    # and, from the longest horizon on, it tracks lane 0's centre (y = 0) within margin_lat
    k_done = int(round(LAT.t_max / cfg.dt))
    assert np.abs(y[k_done:]).max() < TRACKING_TOL
