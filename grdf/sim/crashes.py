"""Per-crash breakdown: who hit whom, in what manoeuvre, seen how by whom.

Every ``collision`` event of a recorded episode is explained from the frame *before*
the crash step (the state the drivers acted on):

- the two parties: kind (HDV/CAV), driving style, speed, acceleration, lane, target
  lane and lateral offset from that lane's centre, whether each was changing lane
  (target lane != lane, or more than ``CHANGING_OFFSET`` off its target lane's centre)
  and whether it had already crashed (a wreck);
- the manoeuvre (:data:`MANOEUVRES`): a pile-up into a wreck, a rear-end in one lane,
  a lane change (the changer running into its new leader, the new follower running
  into the changer, or a side impact with the bodies alongside), two changers into one
  lane, or a crash where both change to different lanes;
- the leader/follower relations the drivers acted on: whether the rear party's
  neighbour query (:func:`grdf.sim.neighbours.neighbours_in_lane` on its lane and on its
  target lane) returned the front party as its leader, which is what its IDM brakes for;
- the deceleration the rear party would have needed to avoid the front one,
  b_need = dv^2 / (2 gap) (0 when it is not closing in), against the braking it applied.

This is an instrument for diagnosing the traffic model (``grdf bench traffic``), not
part of the simulation step.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable
from typing import NamedTuple

import numpy as np

from grdf.sim.config import SimConfig
from grdf.sim.drivers import bumper_gap, centres_of, occupancy
from grdf.sim.episode import RECORDED, EpisodeLog
from grdf.sim.neighbours import LaneOccupancy, neighbours_in_lane
from grdf.sim.road import Road
from grdf.sim.state import CAV, VehicleArrays
from grdf.sim.traffic import HDV_LENGTH, HDV_REAR_OVERHANG

CHANGING_OFFSET = 0.3  # [m] off the target lane's centre: still changing (or drifting)
# A rear-end closes a bumper gap of at most (closing speed x one step) in the crash step;
# bodies that overlapped along x by more than this before contact met side by side.
ALONGSIDE = 1.0  # [m]
STYLE_NAMES = {-1: "cav", 0: "defensive", 1: "normal", 2: "aggressive"}
MANOEUVRES = (
    "into wreck",  # the striker ran into a car that had crashed before
    "rear-end",  # same lane, neither changing
    "changer into new leader",  # the changer, behind, ran into a car ahead in the lane it enters
    "new follower into changer",  # the car behind in the entered lane ran into the changer
    "side impact, changer turning",  # bodies alongside, one changing into the other
    "two changers into one lane",  # both changing, into the same lane
    "both changing",  # both changing, into different lanes (e.g. crossing paths)
)


FrameAt = Callable[[int], tuple[VehicleArrays, LaneOccupancy]]


class Party(NamedTuple):
    """One vehicle of a crash, in the frame before it."""

    vid: int
    kind: str  # "HDV" or "CAV"
    style: str  # "defensive", "normal", "aggressive" or "cav"
    speed: float  # [m/s]
    accel: float  # [m/s^2] applied in the frame before the crash
    lane: int
    target_lane: int
    offset: float  # [m] y minus the centre of its target lane
    changing: bool
    wrecked: bool  # had crashed before this collision


class Crash(NamedTuple):
    """One collision explained (see the module docstring)."""

    time: float  # [s]
    rear: Party  # the party further back (its rear axle behind the other's)
    front: Party
    manoeuvre: str  # one of MANOEUVRES
    striker: int  # vid of the party that moved into the other (the rear one, or the changer)
    rear_saw_front: bool  # the front party was the rear party's leader in its lane or target lane
    gap: float  # [m] bumper gap along x in the frame before (negative: overlapping)
    closing_speed: float  # [m/s] rear speed minus front speed
    b_need: float  # [m/s^2] deceleration the rear party needed to stop closing in before contact
    change_age: float  # [s] since the changer (if any) decided its lane change, else nan
    decided_gap: float  # [m] bumper gap between the two when it decided (nan)
    decided_closing: float  # [m/s] rear minus front speed then (nan)
    decided_seen: bool  # the other party was its new leader or follower then
    youngest: float  # [s] on the road, of the party that appeared last (spawn artefacts)

    @property
    def parties(self) -> str:
        """"HDV-HDV", "HDV-CAV" or "CAV-CAV" (order-free)."""
        kinds = sorted((self.rear.kind, self.front.kind), reverse=True)
        return "-".join(kinds)


def frame_vehicles(a: dict[str, np.ndarray], k: int, config: SimConfig) -> VehicleArrays:
    """The recorded frame ``k`` as vehicle arrays (geometry of the unrecorded fields from
    the configuration: CAVs the platoon's, HDVs highway-env's proportions)."""
    cap = a["x"].shape[1]
    v = VehicleArrays.empty(cap)
    for name in RECORDED:
        getattr(v, name)[:] = a[name][k]
    p = config.platoon
    cav = v.kind == CAV
    v.rear_overhang[:] = np.where(cav, p.rear_overhang, HDV_REAR_OVERHANG * v.length / HDV_LENGTH)
    return v


def _bumper_gap(fr: VehicleArrays, r: int, f: int) -> float:
    """Bumper gap along the road from slot ``r``'s front to slot ``f``'s rear [m]."""
    c = centres_of(fr)
    return float(bumper_gap(fr, c, np.array(r), np.array(f)))


def _party(a: dict[str, np.ndarray], k: int, s: int, lane_width: float) -> Party:
    tgt = int(a["target_lane"][k, s])
    offset = float(a["y"][k, s] - tgt * lane_width)
    lane = int(a["lane"][k, s])
    style = int(a["style"][k, s]) if "style" in a else -2
    return Party(
        vid=int(a["vid"][k, s]), kind="CAV" if a["kind"][k, s] == CAV else "HDV",
        style=STYLE_NAMES.get(style, "?"), speed=float(a["speed"][k, s]),
        accel=float(a["accel"][k, s]), lane=lane, target_lane=tgt, offset=offset,
        changing=bool(tgt != lane or abs(offset) > CHANGING_OFFSET),
        wrecked=bool(a["crashed"][k, s]),
    )


def _manoeuvre(rear: Party, front: Party, alongside: bool) -> tuple[str, int, int]:
    """Manoeuvre name, striker vid and changer vid (-1 if none) of a crash."""
    if rear.wrecked or front.wrecked:
        return "into wreck", front.vid if rear.wrecked else rear.vid, -1
    if rear.changing and front.changing:
        same = rear.target_lane == front.target_lane
        return ("two changers into one lane" if same else "both changing"), rear.vid, rear.vid
    if not rear.changing and not front.changing:
        return "rear-end", rear.vid, -1
    changer = rear if rear.changing else front
    if alongside:
        return "side impact, changer turning", changer.vid, changer.vid
    if changer is rear:
        return "changer into new leader", rear.vid, rear.vid
    return "new follower into changer", rear.vid, front.vid


def _neighbours_of(occ: LaneOccupancy, fr: VehicleArrays, s: int, lanes: list[int]) -> np.ndarray:
    """Leaders and followers of slot ``s`` on the given lanes (flat: fronts, then rears),
    by the simulator's own neighbour rule."""
    q = np.asarray(lanes, dtype=np.int64)
    front, rear = neighbours_in_lane(occ, q, np.full(q.size, s), centres_of(fr).x)
    return np.concatenate([front, rear])


def _decision(a: dict[str, np.ndarray], k: int, r: int, f: int, changer: int,
              config: SimConfig, frames: FrameAt) -> tuple[float, float, float, bool]:
    """(age, bumper gap, closing speed, other party seen) at the latest lane-change
    decision of the changer (the last frame where its target lane left its lane, with
    both parties already on the road); nan/False when there is none."""
    if changer < 0:
        return float("nan"), float("nan"), float("nan"), False
    s, o = (r, f) if a["vid"][k, r] == changer else (f, r)
    alive = ((a["vid"][:k + 1, s] == a["vid"][k, s]) & a["active"][:k + 1, s]
             & (a["vid"][:k + 1, o] == a["vid"][k, o]) & a["active"][:k + 1, o])
    changing = alive & (a["target_lane"][:k + 1, s] != a["lane"][:k + 1, s])
    starts = np.flatnonzero(changing[1:] & ~changing[:-1] & alive[:-1]) + 1
    if starts.size == 0:
        return float("nan"), float("nan"), float("nan"), False
    k0 = int(starts[-1])
    fr, occ = frames(k0)
    seen = bool(np.any(_neighbours_of(occ, fr, s, [int(a["target_lane"][k0, s])]) == o))
    dv = float(a["speed"][k0, r] - a["speed"][k0, f])
    return (k - k0) / config.frequency, _bumper_gap(fr, r, f), dv, seen


def _on_road_for(a: dict[str, np.ndarray], k: int, s: int, frequency: float) -> float:
    """Seconds slot ``s`` has held its current vehicle at frame ``k``."""
    same = (a["vid"][:k + 1, s] == a["vid"][k, s]) & a["active"][:k + 1, s]
    gone = np.flatnonzero(~same)
    return (k - (int(gone[-1]) + 1 if gone.size else 0)) / frequency


def explain_crashes(log: EpisodeLog, config: SimConfig) -> list[Crash]:
    """Every collision event of ``log`` (recorded with arrays) explained."""
    a = log.arrays
    if not a:
        raise ValueError("explain_crashes needs a log recorded with record=True")
    road = Road(config.road)
    w = road.lane_width
    out: list[Crash] = []
    cache: dict[int, tuple[VehicleArrays, LaneOccupancy]] = {}

    def frames(k: int) -> tuple[VehicleArrays, LaneOccupancy]:
        if k not in cache:
            fr = frame_vehicles(a, k, config)
            cache[k] = fr, occupancy(fr, road, centres_of(fr), None, config.drivers)
        return cache[k]

    for e in log.events:
        if e.kind != "collision":
            continue
        k1 = int(round(e.time * config.frequency))
        k = k1 - 1
        if k < 0 or k1 >= log.time.size:
            continue
        sa = np.flatnonzero((a["vid"][k] == e.vid) & a["active"][k])
        sb = np.flatnonzero((a["vid"][k] == e.other) & a["active"][k])
        if sa.size == 0 or sb.size == 0:  # spawned in the crash step itself
            continue
        i, j = int(sa[0]), int(sb[0])
        r, f = (i, j) if a["x"][k, i] <= a["x"][k, j] else (j, i)
        rear, front = _party(a, k, r, w), _party(a, k, f, w)
        fr, occ = frames(k)
        gap = _bumper_gap(fr, r, f)
        man, striker, changer = _manoeuvre(rear, front, alongside=gap < -ALONGSIDE)
        saw = bool(np.any(_neighbours_of(occ, fr, r, [rear.lane, rear.target_lane])[:2] == f))
        dv = rear.speed - front.speed
        b_need = dv * dv / (2.0 * max(gap, 0.05)) if dv > 0 else 0.0
        out.append(Crash(float(e.time), rear, front, man, striker, saw, gap, dv, b_need,
                         *_decision(a, k, r, f, changer, config, frames),
                         min(_on_road_for(a, k, r, config.frequency),
                             _on_road_for(a, k, f, config.frequency))))
    return out


def breakdown_table(crashes: Iterable[Crash], episodes: int) -> list[tuple[str, int, float]]:
    """(label, count, per episode) rows: by parties, manoeuvre, striker style and whether
    the rear party had the front one as its leader."""
    rows: Counter[str] = Counter()
    for c in crashes:
        rows[f"{c.parties}: {c.manoeuvre}"] += 1
        striker = c.rear if c.striker == c.rear.vid else c.front
        rows[f"{c.parties}: {c.manoeuvre} | striker {striker.style}"] += 1
        if c.manoeuvre not in ("into wreck",):
            rows[f"{c.parties}: {c.manoeuvre} | rear saw front {c.rear_saw_front}"] += 1
    return [(label, n, n / max(episodes, 1)) for label, n in sorted(rows.items())]
