"""The emergency scenarios do what they promise, measured over many seeds."""

from __future__ import annotations

import numpy as np

from grdf.sim.episode import run_episode, summarise
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator


def test_cut_in_pressure_is_the_rule() -> None:
    """Over 100 seeds, >= 80 % of episodes see an HDV cut into the platoon's lane between
    two members or with a bumper gap under 20 m ahead of the leader."""
    sim = Simulator(scenario_config("cut-in"))
    hits = 0
    for seed in range(100):
        log = run_episode(sim, ReferenceController(), seed=seed, record=False)
        hits += any(e.kind == "cut_in" for e in log.events)
    print(f"cut-in share over 100 seeds: {hits / 100:.2f}")
    assert hits >= 80


def test_hard_brake_platoon_brakes() -> None:
    sim = Simulator(scenario_config("hard-brake"))
    crashes = 0
    hard = 0
    n = 30
    for seed in range(n):
        log = run_episode(sim, ReferenceController(), seed=seed)
        brake = [e for e in log.events if e.kind == "hard_brake"]
        assert len(brake) == 1
        t0 = brake[0].time
        after = log.time >= t0
        acc = log.platoon_series("accel")[after]
        # Every member brakes, and the platoon ends near the braking car's final speed.
        assert acc.min(axis=0).max() < -1.0
        hard += acc[:, 0].min() < -3.0
        speed = log.platoon_series("speed")[after]
        v_end = float(brake[0].detail.split()[-2])
        collided = summarise(log)["platoon_collisions"] > 0
        assert collided or speed[:, 0].min() < v_end + 5.0
        crashes += collided
    print(f"hard-brake keep-lane collision rate over {n} seeds: {crashes / n:.2f}")
    assert hard >= n // 2
    assert crashes < n


def test_free_has_no_forced_emergency() -> None:
    log = run_episode(Simulator(scenario_config("free", duration=10.0)), ReferenceController(), 0)
    assert not any(e.kind == "hard_brake" for e in log.events)
    assert np.isfinite(log.arrays["x"]).all()
