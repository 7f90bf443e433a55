"""The paper's metrics, per episode, computed from a recorded episode.

Definitions (SPEC, "Metrics"):

- ``collision``: a platoon vehicle collided during the episode (0/1).
- ``avg_speed`` [m/s]: mean speed of the platoon vehicles over the episode.
- ``min_ttc`` [s]: smallest time-to-collision of a platoon vehicle to the vehicle ahead
  of it in its lane, bumper gap / closing speed, closing pairs only, capped at
  ``TTC_CAP`` (an episode without any closing pair scores the cap).
- ``avg_distance`` [m]: mean longitudinal distance between consecutive members (ideal 10).
- reorganisations: a *split* starts when the physical sub-platoons (Eq. 20) go from one
  to several; it is *restored* when they are one again.  ``formation_success`` is the
  share of splits restored within ``SUCCESS_WINDOW`` s, ``formation_time`` [s] the mean
  time from split to restoration of the restored ones (NaN if none).
- ``cut_ins``: HDVs changing into the platoon's lane between members or < 20 m ahead.
- ``lane_changes_per_vehicle``: platoon lane changes divided by the platoon size.
- ``rms_jerk`` [m/s^3]: root-mean-square longitudinal jerk of the platoon vehicles.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grdf.game.coalitions import detect_subplatoons
from grdf.risk.ttc import ttc_to_front
from grdf.sim.episode import EpisodeLog
from grdf.sim.road import lane_index

TTC_CAP = 20.0  # [s] min TTC is reported as at most this
SUCCESS_WINDOW = 15.0  # [s] a split must be restored within this to count as success
METRICS = (
    "collision", "avg_speed", "min_ttc", "avg_distance", "reorganisations",
    "formation_success", "formation_time", "cut_ins", "lane_changes_per_vehicle", "rms_jerk",
)


class Reorganisation(NamedTuple):
    """One split of the platoon and, if it happened, its restoration."""

    start: float  # [s]
    end: float | None  # [s] restoration time, None if never restored
    restored_in_time: bool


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
    counts = np.empty(log.time.size, dtype=np.int64)
    others_mask = a["active"].copy()
    others_mask[:, pl] = False
    for t in range(log.time.size):
        o = np.flatnonzero(others_mask[t])
        part = detect_subplatoons(a["x"][t, pl], a["y"][t, pl], None, a["x"][t, o], a["y"][t, o],
                                  None, lane_width=lane_width)
        counts[t] = len(part)
    return counts


def reorganisations(time: np.ndarray, counts: np.ndarray, window: float = SUCCESS_WINDOW,
                    min_duration: float = 0.5) -> list[Reorganisation]:
    """Splits and restorations from the sub-platoon counts (splits shorter than
    ``min_duration`` s are debounced away)."""
    split = counts > 1
    out: list[Reorganisation] = []
    t_start: float | None = None
    for k in range(1, time.size):
        if split[k] and not split[k - 1]:
            t_start = float(time[k])
        elif not split[k] and split[k - 1] and t_start is not None:
            if float(time[k]) - t_start >= min_duration:
                dur = float(time[k]) - t_start
                out.append(Reorganisation(t_start, float(time[k]), dur <= window))
            t_start = None
    if t_start is not None and float(time[-1]) - t_start >= min_duration:
        out.append(Reorganisation(t_start, None, False))
    return out


def episode_metrics(log: EpisodeLog, lane_width: float = 4.0) -> dict[str, float]:
    """All metrics of one episode (see the module docstring)."""
    a = log.arrays
    pl = log.platoon
    ids = set(int(i) for i in a["vid"][0, pl])
    collided = any(e.kind == "collision" and (e.vid in ids or e.other in ids) for e in log.events)
    x, speed = a["x"][:, pl], a["speed"][:, pl]
    ttc = min_ttc_series(a["x"], a["y"], a["speed"], a["active"], pl, lane_width)
    reorg = reorganisations(log.time, subplatoon_counts(log, lane_width))
    restored = [r for r in reorg if r.end is not None and r.restored_in_time]
    lanes = a["lane"][:, pl]
    dt = float(np.diff(log.time).mean()) if log.time.size > 1 else 1.0
    jerk = np.diff(a["accel"][:, pl], axis=0) / dt
    return {
        "collision": float(collided),
        "avg_speed": float(speed.mean()),
        "min_ttc": float(ttc.min()) if ttc.size else TTC_CAP,
        "avg_distance": float((x[:, :-1] - x[:, 1:]).mean()) if pl.size > 1 else float("nan"),
        "reorganisations": float(len(reorg)),
        "formation_success": (len(restored) / len(reorg)) if reorg else float("nan"),
        "formation_time": (float(np.mean([r.end - r.start for r in restored]))  # type: ignore[operator]
                           if restored else float("nan")),
        "cut_ins": float(sum(e.kind == "cut_in" for e in log.events)),
        "lane_changes_per_vehicle": float((np.diff(lanes, axis=0) != 0).sum() / pl.size),
        "rms_jerk": float(np.sqrt(np.mean(jerk ** 2))) if jerk.size else 0.0,
    }
