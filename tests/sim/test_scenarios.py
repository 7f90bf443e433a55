"""The scenarios are what they promise (issue 9's calibration), measured over seeds.

The default suite checks a small budget of seeds against bounds derived from the 100-seed
measurement (``grdf bench traffic``): each bound is the 0.5 % or 99.5 % quantile of that
figure over 2000 random subsets of the same size drawn from seeds 0-99, so a model whose
traffic is unchanged fails with a chance of about 1 % per figure, while a model that
crashes or jams again fails for certain.  The 100-seed figures themselves (the issue's
numbers) are checked by the tests marked slow.
"""

from __future__ import annotations

import numpy as np
import pytest

from grdf.sim.episode import run_episode, summarise
from grdf.sim.measure import Record, measure_traffic, pooled
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator


def hdv_crashes(recs: list[Record]) -> float:
    """HDV-HDV collisions per episode."""
    return float(np.mean([len(r["hdv_crashes"]) for r in recs]))


def pressure(recs: list[Record]) -> float:
    """Share of episodes with a cut-in into the platoon."""
    return float(np.mean([r["cut_ins"] > 0 for r in recs]))


def free_flow_ratio(recs: list[Record]) -> float:
    """HDV speed near the platoon over those drivers' desired speed."""
    return pooled(recs, "near_all") / pooled(recs, "desired_near")


def test_cut_in_small_budget() -> None:
    # 100 seeds: 0.05 HDV-HDV crashes / episode, merge zone 11.2 m/s, left / middle lanes
    # 23.8 / 21.9 m/s, pressure 0.86.  Bounds: 0.5 % / 99.5 % quantiles of 20-seed subsets.
    recs = measure_traffic(scenario_config("cut-in"), range(20), batch=20)
    assert hdv_crashes(recs) <= 0.15
    assert pooled(recs, "zone_right") <= 12.2
    assert pooled(recs, "window_0") >= 22.8 and pooled(recs, "window_1") >= 20.8
    assert pressure(recs) >= 0.65


@pytest.mark.parametrize("scenario", ["free", "hard-brake"])
def test_fluent_scenarios_small_budget(scenario: str) -> None:
    # 100 seeds: no HDV-HDV crash in either; free flows at 0.88 of the desired speed
    # (10-seed subsets: 0.85-0.91).  At most one crash in 10 episodes is the 0.1.
    recs = measure_traffic(scenario_config(scenario), range(10), batch=10)
    assert hdv_crashes(recs) <= 0.1
    if scenario == "free":
        assert free_flow_ratio(recs) >= 0.85


@pytest.mark.slow
def test_calibration_over_100_seeds() -> None:
    """Issue 9's numbers, seeds 0-99."""
    cut = measure_traffic(scenario_config("cut-in"), range(100), batch=20)
    assert hdv_crashes(cut) <= 0.5
    assert pooled(cut, "zone_right") <= 12.0
    assert pooled(cut, "window_0") >= 20.0 and pooled(cut, "window_1") >= 20.0
    assert pressure(cut) >= 0.80
    for scenario in ("free", "hard-brake"):
        recs = measure_traffic(scenario_config(scenario), range(100), batch=20)
        assert hdv_crashes(recs) <= 0.1
        if scenario == "free":
            assert free_flow_ratio(recs) >= 0.85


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
