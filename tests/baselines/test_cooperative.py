"""SiPLC and SuPLC show their defining behaviours (simultaneous vs successive)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from grdf.baselines.cooperative import CooperativeParams, SiPLC, SuPLC
from grdf.baselines.registry import make_controller, method_names
from grdf.baselines.trigger import TriggerParams, evaluate_trigger
from grdf.bench.traffic import run_methods
from grdf.errors import ConfigError
from grdf.sim.config import HardBrakeConfig, LaneTraffic
from grdf.sim.episode import run_episode
from grdf.sim.interface import ControlInput
from grdf.sim.scenarios import scenario_config
from grdf.sim.scene import Scene, SceneVehicle
from grdf.sim.simulator import Simulator

DECIDE = 3  # decision period [steps]


def empty_road_with_braking_car(duration: float = 20.0):
    """Only the platoon and the car ahead of it, which brakes hard at t = 2 s."""
    cfg = scenario_config("hard-brake", duration=duration)
    traffic = dataclasses.replace(cfg.traffic, lanes=tuple(LaneTraffic(density=0.0)
                                                           for _ in cfg.traffic.lanes))
    hb = HardBrakeConfig(enabled=True, time_range=(2.0, 2.0), decel_range=(4.0, 4.0),
                         final_speed_range=(5.0, 5.0), gap=40.0)
    return dataclasses.replace(cfg, traffic=traffic, hard_brake=hb)


def departures(log, tol: float = 0.2) -> np.ndarray:
    """Time each member first leaves its start lane centre by more than ``tol`` m."""
    y = log.platoon_series("y")
    off = np.abs(y - y[0]) > tol
    return np.array([log.time[np.argmax(off[:, k])] if off[:, k].any() else np.nan
                     for k in range(y.shape[1])])


def test_registry_lists_the_baselines() -> None:
    assert {"keep-lane", "siplc", "suplc"} <= set(method_names())


def test_siplc_members_start_together() -> None:
    cfg = empty_road_with_braking_car()
    ctrl = SiPLC(CooperativeParams(decide_every=DECIDE))
    log = run_episode(Simulator(cfg), ctrl, seed=0)
    starts = [s[0] for s in ctrl.change_started]
    assert len(set(starts)) == 1  # one decision step for all
    dep = departures(log)
    assert np.all(np.isfinite(dep))
    assert dep.max() - dep.min() <= DECIDE / cfg.frequency + 1e-9
    lanes = log.platoon_series("lane")[-1]
    assert len(set(lanes.tolist())) == 1 and lanes[0] != 1  # all moved, formation kept
    assert not any(e.kind == "collision" for e in log.events)


def test_suplc_members_start_in_order() -> None:
    cfg = empty_road_with_braking_car()
    ctrl = SuPLC(CooperativeParams(decide_every=DECIDE))
    log = run_episode(Simulator(cfg), ctrl, seed=0)
    starts = [s[0] for s in ctrl.change_started]
    assert starts == sorted(starts) and len(set(starts)) == len(starts)
    dep = departures(log)
    assert np.all(np.isfinite(dep)) and np.all(np.diff(dep) > 0)
    lanes = log.platoon_series("lane")[-1]
    assert len(set(lanes.tolist())) == 1 and lanes[0] != 1


def test_trigger_prefers_left_and_needs_a_reason() -> None:
    cfg = empty_road_with_braking_car()
    sim = Simulator(cfg)
    inp = sim.reset(0)
    assert not evaluate_trigger(inp, 1, TriggerParams()).fire  # cruising, nothing closing
    # slow the braking car down instantly: TTC drops and the trigger fires, to the left
    slot = int(np.flatnonzero(sim.v.brake_decel != 0)[0])
    sim.v.speed[slot] = 5.0
    trig = evaluate_trigger(sim.control_input(), 1, TriggerParams())
    assert trig.fire and trig.target_lane == 0 and trig.reason in ("risk", "speed")


@pytest.mark.parametrize("method", ["siplc", "suplc"])
def test_baselines_run_the_paper_scenario(method: str) -> None:
    cfg = scenario_config("cut-in", duration=10.0)
    log = run_episode(Simulator(cfg), make_controller(method, cfg), seed=1)
    assert np.isfinite(log.arrays["x"]).all()
    assert log.time[-1] > 0


def test_baselines_follow_the_scenario_platoon() -> None:
    cfg = scenario_config("free")
    cfg = dataclasses.replace(cfg, platoon=dataclasses.replace(cfg.platoon, spacing=12.0,
                                                               speed=22.0))
    for method in ("siplc", "suplc"):
        ctrl = make_controller(method, cfg)
        assert ctrl.exec.params.d_target == 12.0 and ctrl.exec.params.default_speed == 22.0
        assert ctrl.params.trigger.reference_speed == 22.0


def test_bad_cooperative_params_name_the_field() -> None:
    with pytest.raises(ConfigError) as exc:
        CooperativeParams(decide_every=0)
    assert exc.value.field == "decide_every"


def announced_cut_in() -> tuple[ControlInput, int]:
    """The platoon cruising in lane 1 of an empty road but for an HDV beside its leader in
    lane 2 signalling a change into lane 1 (nothing closing, leader at its speed)."""
    cfg = dataclasses.replace(scenario_config("free"), traffic=dataclasses.replace(
        scenario_config("free").traffic, lanes=(LaneTraffic(density=0.0),) * 3))
    sim = Simulator(cfg)
    sim.reset(0, scene=Scene((SceneVehicle(x=cfg.platoon.start_x - 3.0, lane=2, speed=25.0,
                                           target_speed=25.0),)))
    inp = sim.control_input()
    others = inp.active.copy()
    others[inp.platoon] = False
    hdv = int(np.flatnonzero(others)[0])
    target = inp.target_lane.copy()
    target[hdv] = 1
    return inp._replace(target_lane=target), hdv


def test_trigger_ignores_signalled_cut_ins_by_default() -> None:
    """SPEC: no special response to a cut-in; the cut-in trigger is an option."""
    inp, _ = announced_cut_in()
    assert not evaluate_trigger(inp, 1, TriggerParams()).fire
    trig = evaluate_trigger(inp, 1, TriggerParams(react_to_cut_ins=True))
    assert trig.fire and trig.reason == "cut-in" and trig.target_lane == 0


@pytest.mark.slow
def test_keep_lane_in_cut_in_over_100_seeds() -> None:
    """Issue 9: the emergency is real (keep-lane collides in a clear share of episodes,
    measured 0.15 [0.09, 0.23]), mostly where the far lane had room (12 of 15), and the
    braking platoon still averages >= 18 m/s (measured 19.5)."""
    recs = run_methods("cut-in", ["keep-lane"], list(range(100)), workers=2)
    rate = np.mean([r["collision"] for r in recs])
    room = [x for r in recs for x in r["room"]]
    assert 0.08 <= rate <= 0.4
    assert sum(room) > len(room) / 2
    assert np.mean([r["speed"] for r in recs]) >= 18.0
