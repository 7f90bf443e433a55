"""Simulator behaviour: determinism, steady traffic, ramp merging, lane keeping."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from grdf.sim.episode import run_episode, summarise
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator

DIGEST_SNIPPET = (
    "from grdf.sim.scenarios import scenario_config;"
    "from grdf.sim.simulator import Simulator;"
    "from grdf.sim.reference import ReferenceController;"
    "from grdf.sim.episode import run_episode;"
    "print(run_episode(Simulator(scenario_config('{sc}', duration=10.0)),"
    " ReferenceController(), seed={seed}).digest())"
)


@pytest.fixture(scope="module")
def cut_in_log():
    return run_episode(Simulator(scenario_config("cut-in")), ReferenceController(), seed=3)


@pytest.mark.parametrize("scenario", ["cut-in", "hard-brake", "free"])
def test_same_seed_same_episode_bit_for_bit(scenario: str) -> None:
    cfg = scenario_config(scenario, duration=10.0)
    a = run_episode(Simulator(cfg), ReferenceController(), seed=11)
    sim = Simulator(cfg)
    run_episode(sim, ReferenceController(), seed=5)  # reuse of a simulator must not leak state
    b = run_episode(sim, ReferenceController(), seed=11)
    c = run_episode(Simulator(cfg), ReferenceController(), seed=12)
    assert a.digest() == b.digest()
    assert a.digest() != c.digest()
    for k in a.arrays:
        np.testing.assert_array_equal(a.arrays[k], b.arrays[k])


def test_same_seed_across_processes() -> None:
    here = run_episode(Simulator(scenario_config("cut-in", duration=10.0)),
                       ReferenceController(), seed=7).digest()
    out = subprocess.run([sys.executable, "-c", DIGEST_SNIPPET.format(sc="cut-in", seed=7)],
                         capture_output=True, text=True, check=True).stdout.strip()
    assert out == here


def test_traffic_stays_steady_over_long_episode() -> None:
    cfg = scenario_config("free", duration=120.0)
    log = run_episode(Simulator(cfg), ReferenceController(), seed=1)
    hdv = (log.arrays["active"] & (log.arrays["kind"] == 0)).sum(axis=1)
    assert log.time[-1] == pytest.approx(120.0)
    first, last = hdv[: 15 * 20].mean(), hdv[-15 * 20:].mean()
    assert hdv.min() > 0.5 * first
    assert 0.6 * first < last < 1.6 * first
    # the platoon covered far more road than the initial window, so traffic was recycled
    x_lead = log.arrays["x"][:, 0]
    assert x_lead[-1] - x_lead[0] > 1500.0
    assert log.arrays["vid"].max() > hdv.max() * 2


def test_ramp_vehicles_merge_inside_zone_or_wait(cut_in_log) -> None:
    cfg = scenario_config("cut-in")
    a = cut_in_log.arrays
    rc = cfg.road
    on_ramp = a["active"] & (a["lane"] == rc.lanes_count)
    assert on_ramp.any()
    # nobody on the ramp lane beyond its end (the merge obstacle)
    assert np.all(a["x"][on_ramp] <= rc.merge_end + 1e-6)
    # every ramp -> main change happened inside the merge zone
    changes = [e for e in cut_in_log.events
               if e.kind == "lane_change" and e.detail.startswith(f"from {rc.lanes_count} ")]
    assert changes
    for e in changes:
        t = int(round(e.time * cfg.frequency))
        slot = np.flatnonzero(a["vid"][t] == e.vid)[0]
        assert rc.merge_start - 10.0 <= a["x"][t, slot] <= rc.merge_end + 1e-6
    # nobody ever changes from the main road onto the ramp
    assert not any(e.detail.endswith(f"to {rc.lanes_count}") for e in cut_in_log.events
                   if e.kind == "lane_change")


def test_reference_controller_keeps_lane_and_spacing() -> None:
    cfg = scenario_config("free", duration=20.0)
    cfg = cfg.__class__(**{**cfg.__dict__, "traffic": cfg.traffic.__class__(
        lanes=tuple(lt.__class__(density=0.0) for lt in cfg.traffic.lanes))})
    log = run_episode(Simulator(cfg), ReferenceController(), seed=0)
    y = log.platoon_series("y")
    x = log.platoon_series("x")
    assert np.abs(y - 4.0).max() < 1e-9
    np.testing.assert_allclose(x[:, :-1] - x[:, 1:], 10.0, atol=1e-6)
    assert summarise(log)["platoon_collisions"] == 0


def test_hdv_lane_changes_come_from_mobil(cut_in_log) -> None:
    """Every HDV lane change was decided (target lane set) before the car got there, and
    lateral motion is continuous (|dy| per step <= v dt)."""
    a = cut_in_log.arrays
    changes = [e for e in cut_in_log.events if e.kind == "lane_change"]
    assert len(changes) > 5
    for e in changes:
        t = int(round(e.time * 15.0))
        slots = np.flatnonzero((a["vid"][t] == e.vid) & a["active"][t] & ~a["crashed"][t])
        if slots.size == 0:  # left the traffic window in the same step
            continue
        slot = slots[0]
        new_lane = int(e.detail.split()[-1])
        # it was steering there (decided by MOBIL) at some point in the last 2 s; a change
        # aborted late may still carry the car over the line (as in highway-env)
        assert np.any(a["target_lane"][max(t - 30, 0):t, slot] == new_lane)
        assert a["lane"][t - 1, slot] != new_lane
    vid = a["vid"]
    same = (vid[1:] == vid[:-1]) & a["active"][1:] & a["active"][:-1]
    dy = np.abs(np.diff(a["y"], axis=0))
    assert np.all(dy[same] <= a["speed"][:-1][same] / 15.0 + 1e-9)
