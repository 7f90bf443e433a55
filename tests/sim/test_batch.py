"""SimulatorBatch: B episodes in one array set evolve exactly as B lone simulators."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.baselines.registry import make_controller
from grdf.errors import ConfigError
from grdf.sim.batch import SimulatorBatch
from grdf.sim.collision import find_collisions
from grdf.sim.episode import run_batch, run_episode, summarise
from grdf.sim.neighbours import lane_occupancy, neighbours_in_lane
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator


@pytest.mark.parametrize("scenario", ["cut-in", "hard-brake"])
def test_batch_episodes_equal_lone_episodes_bit_for_bit(scenario: str) -> None:
    cfg = scenario_config(scenario, duration=8.0)
    seeds = [21, 22, 23]
    logs = run_batch(SimulatorBatch(cfg, len(seeds)), [ReferenceController() for _ in seeds],
                     seeds)
    for seed, log in zip(seeds, logs):
        alone = run_episode(Simulator(cfg), ReferenceController(), seed=seed)
        assert log.digest() == alone.digest()
        assert len(log.events) == len(alone.events) > 0
    assert len({log.digest() for log in logs}) == len(seeds)


def test_batch_with_lane_changing_controllers_and_early_ends() -> None:
    # SiPLC sets target lanes; with stop_on_platoon_collision some episodes end early
    # while the others go on: each log still equals its lone run.
    cfg = scenario_config("cut-in", duration=10.0)
    # Seeds chosen (2026-12-20, issue 9's traffic) so that with SiPLC 3 and 14 crash (at
    # 4.4 s and 4.7 s) while 1 runs to the end; the test checks that premise rather than
    # those times, which move with every change of the traffic model.
    seeds = [1, 3, 14]
    logs = run_batch(SimulatorBatch(cfg, len(seeds)),
                     [make_controller("siplc", cfg) for _ in seeds], seeds)
    for seed, log in zip(seeds, logs):
        alone = run_episode(Simulator(cfg), make_controller("siplc", cfg), seed=seed)
        assert log.digest() == alone.digest()
    # The premise: some end early, each at its platoon's first collision, others go on.
    ended = [bool(log.time[-1] < cfg.duration - 1e-9) for log in logs]
    assert 0 < sum(ended) < len(logs), [float(log.time[-1]) for log in logs]
    for log, early in zip(logs, ended):
        first = summarise(log)["first_platoon_collision_time"]
        if early:
            assert first == pytest.approx(float(log.time[-1]), abs=1e-9)
        else:
            assert first is None and log.time[-1] == pytest.approx(cfg.duration)


def test_reset_one_episode_mid_batch() -> None:
    cfg = scenario_config("free", duration=4.0)
    batch = SimulatorBatch(cfg, 2)
    batch.reset([1, 2])
    zero = np.zeros((2, cfg.platoon.size))
    for _ in range(20):
        batch.step(zero, zero)
    batch.reset_episode(0, 5)
    for _ in range(10):
        batch.step(zero, zero)
    alone = Simulator(cfg)
    alone.reset(5)
    for _ in range(10):
        alone.step(zero[0], zero[0])
    np.testing.assert_array_equal(batch.episodes[0].v.x, alone.v.x)
    assert batch.episodes[0].time == pytest.approx(alone.time)
    assert batch.episodes[1].step_count == 30


def test_bad_batch_input() -> None:
    cfg = scenario_config("free")
    with pytest.raises(ConfigError, match="size"):
        SimulatorBatch(cfg, 0)
    with pytest.raises(ConfigError, match="seeds"):
        SimulatorBatch(cfg, 2).reset([1])


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 30), st.integers(1, 4), st.integers(0, 10_000))
def test_grouped_queries_equal_per_group_queries(n: int, groups: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    lane_y = np.array([0.0, 4.0, 8.0])
    # Every group gets the same kind of traffic on the same stretch of road.
    x = rng.uniform(0, 60, (groups, n))
    y = rng.choice(lane_y, (groups, n)) + rng.uniform(-1.5, 1.5, (groups, n))
    heading = rng.uniform(-0.3, 0.3, (groups, n))
    length, width, rear = np.full(n * groups, 5.0), np.full(n * groups, 2.0), np.ones(n * groups)
    group = np.repeat(np.arange(groups), n)
    inf = np.full(3, np.inf)
    occ = lane_occupancy(x.ravel(), y.ravel(), np.ones(n * groups, bool), lane_y, 4.0, -inf, inf,
                         group=group)
    lane = rng.integers(-1, 4, n * groups)
    f_all, r_all = neighbours_in_lane(occ, lane, np.arange(n * groups), x.ravel())
    i_all, j_all = find_collisions(x.ravel(), y.ravel(), heading.ravel(), length, width, rear,
                                   group)
    for g in range(groups):
        sl = slice(g * n, (g + 1) * n)
        occ_g = lane_occupancy(x[g], y[g], np.ones(n, bool), lane_y, 4.0, -inf, inf)
        f, r = neighbours_in_lane(occ_g, lane[sl], np.arange(n), x[g])
        np.testing.assert_array_equal(f_all[sl], np.where(f >= 0, f + g * n, f))
        np.testing.assert_array_equal(r_all[sl], np.where(r >= 0, r + g * n, r))
        i, j = find_collisions(x[g], y[g], heading[g], length[:n], width[:n], rear[:n])
        mine = (i_all // n) == g
        np.testing.assert_array_equal(i_all[mine], i + g * n)
        np.testing.assert_array_equal(j_all[mine], j + g * n)
        assert np.all(j_all[mine] // n == g)


@settings(max_examples=8, deadline=None)
@given(st.lists(st.integers(0, 10_000), min_size=1, max_size=4),
       st.sampled_from(["cut-in", "hard-brake", "free"]))
def test_any_batch_of_seeds_equals_its_lone_runs(seeds: list[int], scenario: str) -> None:
    cfg = scenario_config(scenario, duration=3.0)
    logs = run_batch(SimulatorBatch(cfg, len(seeds)), [ReferenceController() for _ in seeds],
                     seeds)
    for seed, log in zip(seeds, logs):
        assert log.digest() == run_episode(Simulator(cfg), ReferenceController(), seed).digest()
