"""Each metric on scripted trajectories with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.eval.metrics import (
    TTC_CAP,
    episode_metrics,
    min_ttc_series,
    reorganisations,
    subplatoon_counts,
)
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
    assert m["reorganisations"] == 0.0 and np.isnan(m["formation_success"])


def test_rms_jerk_and_lane_changes() -> None:
    T = 11
    acc = np.tile(np.arange(T)[:, None] * 0.2, (1, 3))  # +0.2 m/s^2 per 0.1 s = 2 m/s^3
    y = np.full((T, 3), 4.0)
    y[6:, 1] = 0.0  # member 1 changes to lane 0 once
    log = scripted(np.tile([20.0, 10.0, 0.0], (T, 1)), y, np.full((T, 3), 25.0), accel=acc)
    m = episode_metrics(log)
    assert m["rms_jerk"] == pytest.approx(2.0)
    assert m["lane_changes_per_vehicle"] == pytest.approx(1 / 3)


def test_reorganisation_success_and_time() -> None:
    t = np.arange(0, 40, 0.5)
    counts = np.ones(t.size, int)
    counts[(t >= 5) & (t < 11)] = 2  # split at 5 s, restored at 11 s: 6 s, success
    counts[(t >= 20) & (t < 36)] = 3  # split at 20 s, restored at 36 s: 16 s > 15 s
    r = reorganisations(t, counts)
    assert [(x.start, x.end, x.restored_in_time) for x in r] == [(5.0, 11.0, True),
                                                                (20.0, 36.0, False)]
    counts[t >= 38] = 2  # a split still open at the end is not restored
    assert reorganisations(t, counts)[-1].end is None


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
    assert m["formation_success"] == 1.0
    assert m["formation_time"] == pytest.approx(1.5)
    # an intruder between members 0 and 1 also splits
    x2 = x.copy()
    x2[:, 3] = 15.0
    assert subplatoon_counts(scripted(x2, np.full((T, 4), 4.0), np.full((T, 4), 25.0)))[0] == 2
