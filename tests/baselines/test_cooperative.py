"""SiPLC and SuPLC show their defining behaviours (simultaneous vs successive)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from grdf.baselines.cooperative import (
    CooperativeLaneChange,
    CooperativeParams,
    SiPLC,
    SuPLC,
)
from grdf.baselines.registry import make_controller, method_names
from grdf.baselines.trigger import GapParams, TriggerParams, evaluate_trigger
from grdf.bench.traffic import run_scenario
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


class _Recorder:
    """Drives with a baseline and keeps each step's snapshot and the targets decided at it."""

    def __init__(self, ctrl: CooperativeLaneChange) -> None:
        self.ctrl = ctrl
        self.name = ctrl.name
        self.steps: list[tuple[ControlInput, np.ndarray]] = []

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        self.ctrl.reset(inp, rng)
        self.steps = [(inp, self.ctrl.target_lanes.copy())]

    def act(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        out = self.ctrl.act(inp)
        self.steps.append((inp, self.ctrl.target_lanes.copy()))
        return out


def _room(inp: ControlInput, lane: int, x_rear: float, x_front: float, gp: GapParams) -> bool:
    """Whether ``lane`` has room for bodies with rear axles in [x_rear, x_front]: nobody
    beside them, and bumper gaps to the first vehicle ahead >= jam_gap + time_gap_front v
    and to the first behind >= jam_gap + time_gap_rear v_behind (GapParams without its
    closing-speed term, so never stricter than the rule the methods use)."""
    others = inp.active.copy()
    others[inp.platoon] = False
    idx = np.flatnonzero(others & (inp.lane == lane))
    x, v, L = inp.x[idx], inp.speed[idx], 5.0
    if np.any((x > x_rear - L) & (x < x_front + L)):
        return False
    v_ego = float(inp.speed[inp.platoon[0]])
    ahead, behind = x > x_front, x <= x_rear
    if ahead.any() and x[ahead].min() - x_front - L < gp.jam_gap + gp.time_gap_front * v_ego:
        return False
    if behind.any():
        j = int(np.argmax(np.where(behind, x, -np.inf)))
        if x_rear - x[j] - L < gp.jam_gap + gp.time_gap_rear * v[j]:
            return False
    return True


def _changes(rec: _Recorder) -> list[tuple[ControlInput, np.ndarray, np.ndarray, np.ndarray]]:
    """(snapshot, targets before, members whose target changed, their new lanes) at every
    change."""
    out = []
    for (_, before), (inp, after) in zip(rec.steps[:-1], rec.steps[1:]):
        k = np.flatnonzero(before != after)
        if k.size:
            out.append((inp, before, k, after[k]))
    return out


@pytest.mark.parametrize("method", ["siplc", "suplc"])
def test_baselines_change_lanes_as_defined_in_the_paper_scenario(method: str) -> None:
    # Case 1 (cut-ins at the merge), 10 s episodes until at least three lane changes (and,
    # for SuPLC, a follower's) have been checked, at most 16 seeds
    cfg = scenario_config("cut-in", duration=10.0)
    n_changes = n_followers = 0
    for seed in range(16):
        if n_changes >= 3 and (method == "siplc" or n_followers >= 1):
            break
        ctrl = make_controller(method, cfg)
        assert isinstance(ctrl, SiPLC if method == "siplc" else SuPLC)
        params = ctrl.params
        rec = _Recorder(ctrl)
        log = run_episode(Simulator(cfg), rec, seed=seed)
        assert log.controller == method and np.isfinite(log.arrays["x"]).all()
        for inp, prev, members, lanes in _changes(rec):
            n_changes += 1
            pl = inp.platoon
            assert inp.step % params.decide_every == 0  # only at decision steps
            # to one adjacent lane, the same for all who change
            assert np.all(np.abs(lanes - inp.lane[pl[members]]) == 1)
            assert len(set(lanes.tolist())) == 1
            lane = int(lanes[0])
            if method == "siplc":
                # all members at once, into room beside the whole platoon
                assert members.tolist() == list(range(pl.size))
                assert _room(inp, lane, float(inp.x[pl[-1]]), float(inp.x[pl[0]]), params.gap)
            else:
                # one member per decision, the leader first, then each member once the one
                # ahead of it has that target and is across (arrived_tolerance of the centre)
                (k,) = members.tolist()
                if k > 0:
                    n_followers += 1
                    assert prev[k - 1] == lane
                    i_ahead = int(pl[k - 1])
                    assert abs(inp.y[i_ahead] - lane * inp.lane_width) < params.arrived_tolerance
                else:
                    assert np.all(prev != lane)  # a new manoeuvre starts with the leader
                i = int(pl[k])
                assert _room(inp, lane, float(inp.x[i]), float(inp.x[i]), params.gap)
    assert n_changes >= 3 and (method == "siplc" or n_followers >= 1), (n_changes, n_followers)


def test_baselines_follow_the_scenario_platoon() -> None:
    cfg = scenario_config("free")
    cfg = dataclasses.replace(cfg, platoon=dataclasses.replace(cfg.platoon, spacing=12.0,
                                                               speed=22.0))
    for method in ("siplc", "suplc"):
        ctrl = make_controller(method, cfg)
        assert isinstance(ctrl, CooperativeLaneChange)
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
    return dataclasses.replace(inp, target_lane=target), hdv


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
    recs = run_scenario("cut-in", ["keep-lane"], list(range(100)), workers=2, traffic=False)
    rate = np.mean([r["collision"] for r in recs])
    room = [x for r in recs for x in r["room"]]
    assert 0.08 <= rate <= 0.4
    assert sum(room) > len(room) / 2
    assert np.mean([r["speed"] for r in recs]) >= 18.0
