"""What an episode reports: events and the result of one step."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grdf.sim.state import VehicleArrays

CUT_IN_GAP = 20.0  # [m] bumper gap ahead of the frontmost member under which a change is a cut-in


class Event(NamedTuple):
    """Something that happened during an episode."""

    time: float  # [s]
    kind: str  # "collision", "lane_change", "cut_in", "hard_brake", "cleared"
    vid: int  # vehicle id (first vehicle for collisions)
    other: int  # second vehicle id, or -1
    detail: str  # e.g. "between 0-1", "ahead", "from 2 to 1"


class StepInfo(NamedTuple):
    """What one ``step`` did."""

    time: float  # [s] after the step
    platoon_collision: bool  # a platoon vehicle collided in this step
    events: list[Event]


def cut_in_detail(v: VehicleArrays, platoon: np.ndarray, i: int) -> str:
    """Where HDV slot ``i``, starting a change into ``v.target_lane[i]``, cuts into the
    platoon: "between a-b" (two members there), "ahead of a, gap g m" (bumper gap under
    CUT_IN_GAP ahead of the frontmost member there) or "" (not a cut-in)."""
    lane_new = int(v.target_lane[i])
    members = platoon[(v.lane[platoon] == lane_new) & v.active[platoon]]
    if members.size == 0:
        return ""
    members = members[np.argsort(-v.x[members])]
    xs = v.x[members]
    head = members[0]
    front_gap = (v.x[i] - v.rear_overhang[i]) - (xs[0] - v.rear_overhang[head] + v.length[head])
    if v.x[i] > xs[0] and front_gap < CUT_IN_GAP:
        return f"ahead of {int(v.vid[head])}, gap {front_gap:.1f} m"
    between = np.flatnonzero((xs[1:] < v.x[i]) & (v.x[i] < xs[:-1]))
    if between.size:
        a = int(between[0])
        return f"between {int(v.vid[members[a]])}-{int(v.vid[members[a + 1]])}"
    return ""
