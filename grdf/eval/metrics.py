"""The paper's metrics, per episode, computed from a recorded episode.

Definitions (SPEC, "Metrics"):

- ``collision``: a platoon vehicle collided during the episode (0/1).
- ``avg_speed`` [m/s]: mean speed of the platoon vehicles over the episode.
- ``min_ttc`` [s]: smallest time-to-collision of a platoon vehicle to the vehicle ahead
  of it in its lane, bumper gap / closing speed, closing pairs only, capped at
  ``TTC_CAP`` (an episode without any closing pair scores the cap).
- ``avg_distance`` [m]: the longitudinal distance between consecutive members, averaged
  over the pairs and then over the episode's steps (ideal 10 m, rear axle to rear axle, as
  the paper's initial formation).  "Consecutive" is in order along the road, whatever the
  lane: during a split two members side by side in adjacent lanes are 0 m apart, and a
  member that overtakes another swaps places with it.  Per step it equals
  (x_first - x_last) / (n - 1), the platoon's length per gap.
- reorganisations: a *split* starts when the physical sub-platoons (Eq. 20) go from one
  to several (splits shorter than 0.5 s are debounced away); it is *restored* when they
  are one again.  Every split has a formation time [s] from split to restoration; one
  still open at the end of the record is *censored* there (its time is a lower bound and
  marked).  Its outcome: ``success`` when restored within ``SUCCESS_WINDOW`` s,
  ``failed`` when not restored within the window and the window fits in the record,
  ``censored`` when it is not restored and the window does not fit (unknown, counted in
  neither).  The formation success rate is pooled over episodes: successes / (successes +
  failures) of all their splits (see grdf.eval.report).
- ``cut_ins``: HDVs changing into the platoon's lane between members or < 20 m ahead.
- ``lane_changes_per_vehicle``: platoon lane changes divided by the platoon size.
- ``rms_jerk`` [m/s^3]: root-mean-square longitudinal jerk of the platoon vehicles.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grdf.game.coalitions import subplatoon_count_frames
from grdf.risk.ttc import ttc_to_front
from grdf.sim.episode import EpisodeLog
from grdf.sim.road import lane_index

TTC_CAP = 20.0  # [s] min TTC is reported as at most this
SUCCESS_WINDOW = 15.0  # [s] a split must be restored within this to count as success
MIN_SPLIT = 0.5  # [s] shorter splits are debounced away (a member wobbling on Eq. 20's edge)
METRICS = (
    "collision", "avg_speed", "min_ttc", "avg_distance", "reorganisations",
    "formation_successes", "formation_failures", "formation_times", "formation_censored",
    "cut_ins", "lane_changes_per_vehicle", "rms_jerk",
)  # the fields of an episode's metrics (formation_times/_censored: one entry per split)


class Reorganisation(NamedTuple):
    """One split of the platoon, its formation time and its outcome."""

    start: float  # [s]
    end: float | None  # [s] restoration time, None if never restored in the record
    time: float  # [s] end - start, or (end of record - start) when censored
    outcome: str  # "success", "failed" or "censored" (see the module docstring)

    @property
    def censored(self) -> bool:
        """The formation time is a lower bound: the split was open at the end of the record."""
        return self.end is None


def min_ttc_series(
    x: np.ndarray, y: np.ndarray, speed: np.ndarray, active: np.ndarray, platoon: np.ndarray,
    lane_width: float = 4.0, length: float = 5.0, cap: float = TTC_CAP,
) -> np.ndarray:
    """Per step, the smallest TTC of any platoon vehicle to the vehicle ahead in its lane.

    Arrays are (T, N) over vehicle slots.  "In its lane": reference point within
    lane_width/2 + 1 m of the member's lane centre line (the simulator's neighbour rule).
    """
    lane_c = lane_index(y[:, platoon], lane_width) * lane_width  # (T, n)
    ttc = ttc_to_front(x, y, speed, active, platoon, lane_c, lane_width, length)
    return np.minimum(ttc.min(axis=1), cap)


def subplatoon_counts(log: EpisodeLog, lane_width: float = 4.0) -> np.ndarray:
    """Number of physical sub-platoons (Eq. 20) at every recorded step."""
    a = log.arrays
    pl = log.platoon
    others = a["active"].copy()
    others[:, pl] = False
    return subplatoon_count_frames(a["x"][:, pl], a["y"][:, pl], a["x"], a["y"], others,
                                   lane_width=lane_width)


def split_outcome(time: float, restored: bool, observed: float,
                  window: float = SUCCESS_WINDOW) -> str:
    """Outcome of a split restored (or still open) after ``time`` s, of which ``observed`` s
    were in the record: success within the window, failed when the window was seen whole,
    else censored."""
    if restored and time <= window:
        return "success"
    return "failed" if observed >= window else "censored"


def reorganisations(time: np.ndarray, counts: np.ndarray, window: float = SUCCESS_WINDOW,
                    min_duration: float = MIN_SPLIT) -> list[Reorganisation]:
    """Every split of the sub-platoon counts, with its formation time and outcome."""
    split = counts > 1
    out: list[Reorganisation] = []
    t_start: float | None = None
    t_end = float(time[-1])
    for k in range(1, time.size):
        if split[k] and not split[k - 1]:
            t_start = float(time[k])
        elif not split[k] and split[k - 1] and t_start is not None:
            dur = float(time[k]) - t_start
            if dur >= min_duration:
                out.append(Reorganisation(t_start, float(time[k]), dur,
                                          split_outcome(dur, True, t_end - t_start, window)))
            t_start = None
    if t_start is not None and t_end - t_start >= min_duration:
        seen = t_end - t_start
        out.append(Reorganisation(t_start, None, seen, split_outcome(seen, False, seen, window)))
    return out


def average_distance(x: np.ndarray) -> float:
    """Mean longitudinal distance [m] between members consecutive along the road, per step
    over the n - 1 gaps, then over the steps; ``x`` is (T, n) rear-axle positions."""
    if x.shape[1] < 2:
        return float("nan")
    gaps = np.diff(np.sort(x, axis=1), axis=1)  # ascending x: each gap >= 0
    return float(gaps.mean())


def episode_metrics(log: EpisodeLog, lane_width: float = 4.0) -> dict[str, object]:
    """All metrics of one episode (see the module docstring)."""
    a = log.arrays
    pl = log.platoon
    ids = set(int(i) for i in a["vid"][0, pl])
    collided = any(e.kind == "collision" and (e.vid in ids or e.other in ids) for e in log.events)
    speed = a["speed"][:, pl]
    ttc = min_ttc_series(a["x"], a["y"], a["speed"], a["active"], pl, lane_width)
    reorg = reorganisations(log.time, subplatoon_counts(log, lane_width))
    lanes = a["lane"][:, pl]
    dt = float(np.diff(log.time).mean()) if log.time.size > 1 else 1.0
    jerk = np.diff(a["accel"][:, pl], axis=0) / dt
    return {
        "collision": float(collided),
        "avg_speed": float(speed.mean()),
        "min_ttc": float(ttc.min()) if ttc.size else TTC_CAP,
        "avg_distance": average_distance(a["x"][:, pl]),
        "reorganisations": float(len(reorg)),
        "formation_successes": sum(r.outcome == "success" for r in reorg),
        "formation_failures": sum(r.outcome == "failed" for r in reorg),
        "formation_times": [r.time for r in reorg],
        "formation_censored": [r.censored for r in reorg],
        "cut_ins": float(sum(e.kind == "cut_in" for e in log.events)),
        "lane_changes_per_vehicle": float((np.diff(lanes, axis=0) != 0).sum() / pl.size),
        "rms_jerk": float(np.sqrt(np.mean(jerk ** 2))) if jerk.size else 0.0,
    }
