"""Each metric on scripted trajectories with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.errors import ConfigError
from grdf.eval.metrics import (
    TTC_CAP,
    average_distance,
    episode_metrics,
    min_ttc_series,
    reorganisations,
    split_outcome,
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


def test_min_ttc_uses_the_members_recorded_length() -> None:
    """8 m members (SimConfig allows platoon lengths in [2, 20]): bumper gap (120 - 100) - 8
    = 12 m, closing 10 m/s -> 1.2 s (a fixed 5 m gave 1.5 s)."""
    T = 3
    x = np.array([[100.0, 88.0, 76.0, 120.0]] * T)
    log = scripted(x, np.full((T, 4), 4.0), np.array([[25.0, 25.0, 25.0, 15.0]] * T))
    log.arrays["length"] = np.array([[8.0, 8.0, 8.0, 5.0]] * T)
    assert episode_metrics(log)["min_ttc"] == pytest.approx(1.2)


def test_min_ttc_with_recorded_5m_lengths_is_bit_for_bit_the_default() -> None:
    rng = np.random.default_rng(3)
    T, N = 50, 6
    x = rng.uniform(0, 200, (T, N))
    y = rng.choice([0.0, 4.0, 8.0], (T, N)) + rng.uniform(-1, 1, (T, N))
    v = rng.uniform(10, 30, (T, N))
    act = rng.random((T, N)) < 0.9
    pl = np.arange(3)
    default = min_ttc_series(x, y, v, act, pl)
    recorded = min_ttc_series(x, y, v, act, pl, 4.0, np.full((T, 3), 5.0))
    assert default.tobytes() == recorded.tobytes()
    log = scripted(x, y, v)
    log.arrays["active"] = act
    before = episode_metrics(log)
    log.arrays["length"] = np.full((T, N), 5.0)
    assert episode_metrics(log) == before


def _split_log(events, t_end: float = 40.0) -> EpisodeLog:
    """Three members at 25 m/s, member 2 one lane over from 5 s on (one open split)."""
    t = np.round(np.arange(0, t_end + 1e-9, 0.1), 10)
    lead = 100 + 25 * t
    x = np.stack([lead, lead - 10, lead - 20, lead + 500], 1)
    y = np.full((t.size, 4), 4.0)
    y[t >= 5, 2] = 8.0
    log = scripted(x, y, np.full((t.size, 4), 25.0), events=events)
    log.time = t
    return log


def test_split_open_at_a_platoon_collision_is_censored_there() -> None:
    """The record goes on past the collision (stop_on_platoon_collision=False): the split
    from 5 s is censored at the collision at 10 s (5 s, window unseen: not a failure)."""
    m = episode_metrics(_split_log([Event(10.0, "collision", 2, 3, "")]))
    assert m["formation_times"] == [pytest.approx(5.0)] and m["formation_censored"] == [True]
    assert (m["formation_successes"], m["formation_failures"]) == (0, 0)
    # the same as a record that stopped at the collision
    stopped = episode_metrics(_split_log([Event(10.0, "collision", 2, 3, "")], t_end=10.0))
    assert {k: stopped[k] for k in ("formation_times", "formation_censored", "reorganisations")} == {
        k: m[k] for k in ("formation_times", "formation_censored", "reorganisations")}
    # an HDV-HDV collision does not censor
    m = episode_metrics(_split_log([Event(10.0, "collision", 3, 9, "")]))
    assert m["formation_times"] == [pytest.approx(35.0)] and m["formation_failures"] == 1


@pytest.mark.parametrize(("call", "field"), [
    (lambda: reorganisations(np.zeros(0), np.zeros(0, int)), "counts"),
    (lambda: reorganisations(np.arange(5.0), np.ones(3, int)), "counts"),
    (lambda: reorganisations(np.arange(5.0), np.array([1, 2, 2, 1, 1]), window=-1), "window"),
    (lambda: reorganisations(np.arange(5.0), np.array([1, 2, 2, 1, 1]), window=float("nan")), "window"),
    (lambda: split_outcome(float("nan"), True, 20.0), "time"),
    (lambda: split_outcome(1.0, True, 20.0, window=float("nan")), "window"),
    (lambda: average_distance(np.array([100.0, 90.0])), "x"),
    (lambda: average_distance(np.zeros((0, 3))), "x"),
    (lambda: min_ttc_series(np.zeros((2, 4)), np.zeros((2, 4)), np.zeros((2, 4)), np.ones((2, 4), bool),
                            np.arange(3), lane_width=0.0), "lane_width"),
    (lambda: min_ttc_series(np.zeros((2, 4)), np.zeros((2, 4)), np.zeros((2, 4)), np.ones((2, 4), bool),
                            np.arange(3), cap=-1.0), "cap"),
    (lambda: min_ttc_series(np.zeros((2, 4)), np.zeros((2, 3)), np.zeros((2, 4)), np.ones((2, 4), bool),
                            np.arange(3)), "x"),
    (lambda: min_ttc_series(np.zeros((0, 4)), np.zeros((0, 4)), np.zeros((0, 4)), np.ones((0, 4), bool),
                            np.arange(3)), "x"),
    (lambda: min_ttc_series(np.zeros((2, 4)), np.zeros((2, 4)), np.zeros((2, 4)), np.ones((2, 4), bool),
                            np.array([0, 7])), "platoon"),
    (lambda: episode_metrics(_split_log([]), lane_width=float("nan")), "lane_width"),
])
def test_bad_metric_input_names_the_field(call, field) -> None:
    with pytest.raises(ConfigError, match=f"^{field}="):
        call()


def test_zero_frame_log_is_rejected() -> None:
    log = _split_log([])
    log.time = log.time[:0]
    log.arrays = {k: v[:0] for k, v in log.arrays.items()}
    with pytest.raises(ConfigError, match="^log="):
        episode_metrics(log)


def test_a_distribution_plot_keeps_every_methods_slot_whole() -> None:
    from grdf.eval.report import distribution_figure

    recs = [{"method": "grdf", "avg_speed": 20.0}, {"method": "grdf", "avg_speed": 22.0}]
    fig = distribution_figure(recs, ["grdf", "grdf-gt", "rrl"], "avg_speed", "box", "cut-in")
    (ax,) = fig.axes
    assert ax.get_xlim() == (0.5, 3.5)  # the last slot's "no data" is not cut at the edge
    assert [t.get_position()[0] for t in ax.texts if t.get_text() == "no data"] == [2, 3]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["grdf", "grdf-gt", "rrl"]
