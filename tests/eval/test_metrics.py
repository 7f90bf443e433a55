"""Each metric on scripted trajectories with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.eval.metrics import (
    TTC_CAP,
    average_distance,
    episode_metrics,
    min_ttc_series,
    reorganisations,
    subplatoon_counts,
)
from grdf.eval.report import summarise_records
from grdf.sim.episode import EpisodeLog
from grdf.sim.simulator import Event


def scripted(x, y, speed, accel=None, kind=None, events=(), dt=0.1, n_platoon=3) -> EpisodeLog:
    """EpisodeLog from (T, N) arrays; the first ``n_platoon`` slots are the platoon."""
    x = np.asarray(x, float)
    T, N = x.shape
    arrays = {
        "active": np.ones((T, N), bool),
        "kind": np.asarray(kind if kind is not None else [[1] * n_platoon + [0] * (N - n_platoon)] * T),
        "vid": np.tile(np.arange(N), (T, 1)),
        "x": x, "y": np.asarray(y, float), "heading": np.zeros((T, N)),
        "speed": np.asarray(speed, float),
        "accel": np.zeros((T, N)) if accel is None else np.asarray(accel, float),
        "lane": np.rint(np.asarray(y, float) / 4.0).astype(int), "crashed": np.zeros((T, N), bool),
    }
    return EpisodeLog(np.arange(T) * dt, arrays, list(events), np.arange(n_platoon), 0, "test")


def test_min_ttc_closing_pair() -> None:
    # member at 0 m doing 25 m/s, HDV ahead at 30 m doing 20 m/s: gap 25 m, closing 5 m/s
    x = np.array([[0.0, -10.0, -20.0, 30.0]])
    y = np.array([[4.0, 4.0, 4.0, 4.0]])
    v = np.array([[25.0, 25.0, 25.0, 20.0]])
    ttc = min_ttc_series(x, y, v, np.ones_like(x, bool), np.arange(3))
    assert ttc[0] == pytest.approx(5.0)


def test_min_ttc_ignores_opening_pairs_and_other_lanes() -> None:
    x = np.array([[0.0, -10.0, -20.0, 30.0, 8.0]])
    y = np.array([[4.0, 4.0, 4.0, 4.0, 8.0]])  # the car at 8 m is in the next lane
    v = np.array([[25.0, 25.0, 25.0, 30.0, 1.0]])
    ttc = min_ttc_series(x, y, v, np.ones_like(x, bool), np.arange(3))
    assert ttc[0] == TTC_CAP


def test_avg_distance_speed_and_collision() -> None:
    T = 5
    x = np.tile([24.0, 12.0, 0.0], (T, 1)) + np.arange(T)[:, None] * 2.5
    log = scripted(x, np.full((T, 3), 4.0), np.tile([24.0, 25.0, 26.0], (T, 1)),
                   events=[Event(0.2, "collision", 1, 7, "")])
    m = episode_metrics(log)
    assert m["avg_distance"] == pytest.approx(12.0)
    assert m["avg_speed"] == pytest.approx(25.0)
    assert m["collision"] == 1.0
    assert m["reorganisations"] == 0.0 and m["formation_times"] == []


def test_rms_jerk_and_lane_changes() -> None:
    T = 11
    acc = np.tile(np.arange(T)[:, None] * 0.2, (1, 3))  # +0.2 m/s^2 per 0.1 s = 2 m/s^3
    y = np.full((T, 3), 4.0)
    y[6:, 1] = 0.0  # member 1 changes to lane 0 once
    log = scripted(np.tile([20.0, 10.0, 0.0], (T, 1)), y, np.full((T, 3), 25.0), accel=acc)
    m = episode_metrics(log)
    assert m["rms_jerk"] == pytest.approx(2.0)
    assert m["lane_changes_per_vehicle"] == pytest.approx(1 / 3)


def test_average_distance_is_along_the_road_whatever_the_lane() -> None:
    x = np.array([[20.0, 10.0, 0.0],  # line formation: gaps 10, 10 -> 10
                  [20.0, 20.0, 6.0],  # member 1 beside the leader in the next lane: 0, 14 -> 7
                  [20.0, 25.0, 14.0]])  # member 1 overtook: along the road 14, 20, 25 -> 5.5
    assert average_distance(x) == pytest.approx((10.0 + 7.0 + 5.5) / 3)  # 7.5
    # platoon order would give (20-25 + 25-14)/2 = 3 (signed) or (5 + 11)/2 = 8 (absolute)
    assert np.isnan(average_distance(np.zeros((4, 1))))


def test_reorganisation_times_and_outcomes() -> None:
    t = np.arange(0, 40, 0.5)  # record ends at 39.5 s
    counts = np.ones(t.size, int)
    counts[(t >= 5) & (t < 11)] = 2  # split at 5 s, restored at 11 s: 6 s, success
    counts[(t >= 20) & (t < 36)] = 3  # split at 20 s, restored at 36 s: 16 s > 15 s, failed
    counts[t >= 38] = 2  # open from 38 s: 1.5 s seen, its 15 s window does not fit: censored
    got = [(r.start, r.end, r.time, r.outcome, r.censored) for r in reorganisations(t, counts)]
    assert got == [(5.0, 11.0, 6.0, "success", False), (20.0, 36.0, 16.0, "failed", False),
                   (38.0, None, 1.5, "censored", True)]
    counts[:] = 1
    counts[t >= 10] = 2  # open from 10 s: 29.5 s seen, the window fits, never restored: failed
    assert [(r.time, r.outcome, r.censored) for r in reorganisations(t, counts)] == \
        [(29.5, "failed", True)]
    t = np.arange(50) * 0.1
    counts = np.where((t > 0.95) & (t < 1.35), 2, 1)  # split 1.0 s .. 1.4 s: 0.4 s, debounced
    assert reorganisations(t, counts) == []


def test_pooled_success_and_formation_times_over_episodes() -> None:
    def rec(seed: int, ok: int, failed: int, times: list[float], cens: list[bool]) -> dict:
        return {"method": "m", "seed": seed, "formation_successes": ok,
                "formation_failures": failed, "formation_times": times,
                "formation_censored": cens}

    records = [rec(0, 1, 1, [4.0, 16.0], [False, False]),  # a success and a late restoration
               rec(1, 1, 0, [2.0, 3.0], [False, True]),  # a success and a censored split
               rec(2, 0, 0, [], [])]  # no split
    s = summarise_records(records, ["m"], "hard-brake")["m"]
    # pooled 2 of 3 decided splits (the mean of per-episode ratios would be 0.75)
    assert s["formation_success"]["mean"] == pytest.approx(2 / 3)
    assert s["formation_success"]["n"] == 3 and s["formation_success"]["interval"] == "wilson"
    assert s["formation_time"]["mean"] == pytest.approx((4 + 16 + 2) / 3)  # restored ones
    assert s["formation_time_all"]["mean"] == pytest.approx((4 + 16 + 2 + 3) / 4)  # lower bound
    assert s["formation_censored"]["n"] == 1


def test_subplatoon_counts_and_formation_metrics() -> None:
    T = 40  # 0.1 s steps
    x = np.tile([20.0, 10.0, 0.0, 200.0], (T, 1))
    y = np.full((T, 4), 4.0)
    y[10:25, 2] = 0.0  # member 2 in the next lane from 1.0 s to 2.5 s
    log = scripted(x, y, np.full((T, 4), 25.0))
    c = subplatoon_counts(log)
    assert c[:10].tolist() == [1] * 10 and c[10:25].tolist() == [2] * 15 and c[25] == 1
    m = episode_metrics(log)
    assert m["reorganisations"] == 1.0
    assert (m["formation_successes"], m["formation_failures"]) == (1, 0)
    assert m["formation_times"] == [pytest.approx(1.5)] and m["formation_censored"] == [False]
    # an intruder between members 0 and 1 also splits
    x2 = x.copy()
    x2[:, 3] = 15.0
    assert subplatoon_counts(scripted(x2, np.full((T, 4), 4.0), np.full((T, 4), 25.0)))[0] == 2
