"""The per-crash breakdown explains hand-built crashes the way a hand analysis does."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.sim.config import SimConfig
from grdf.sim.crashes import explain_crashes
from grdf.sim.episode import RECORDED, EpisodeLog
from grdf.sim.simulator import Event
from grdf.sim.state import CAV, HDV

CFG = SimConfig()  # 3 lanes of 4 m, 15 Hz, 5 m cars with a 1 m rear overhang
FRAMES = 12


def two_car_log(rear: dict, front: dict, crash_frame: int = FRAMES - 1,
                front_target_from: int = 0) -> EpisodeLog:
    """Two HDVs (vids 10 and 11) held still at the given states in every frame; the front
    car's target lane is its ``target_lane`` from frame ``front_target_from`` on."""
    n = 3  # slot 0: an idle CAV far away, slots 1 (rear) and 2 (front)
    a = {k: np.zeros((FRAMES, n), dtype=float) for k in RECORDED}
    for k in ("active", "crashed"):
        a[k] = np.zeros((FRAMES, n), dtype=bool)
    for k in ("kind", "vid", "lane", "target_lane", "style"):
        a[k] = np.zeros((FRAMES, n), dtype=np.int64)
    a["active"][:] = True
    a["length"][:] = 5.0
    a["kind"][:, 0], a["vid"][:, 0], a["x"][:, 0], a["style"][:, 0] = CAV, 0, -500.0, -1
    for slot, (car, vid) in enumerate(((rear, 10), (front, 11)), start=1):
        a["kind"][:, slot], a["vid"][:, slot], a["style"][:, slot] = HDV, vid, car.get("style", 1)
        for k in ("x", "y", "speed", "accel", "lane"):
            a[k][:, slot] = car[k]
        a["target_lane"][:, slot] = car["lane"]
        a["crashed"][:, slot] = car.get("crashed", False)
    a["target_lane"][front_target_from:, 2] = front.get("target_lane", front["lane"])
    time = np.arange(FRAMES) / CFG.frequency
    ev = [Event(float(time[crash_frame]), "collision", 10, 11, "kinds 0-0")]
    return EpisodeLog(time, a, ev, np.array([0]), 0, "test")


def car(x: float, lane: int, speed: float, y: float | None = None, **kw) -> dict:
    return {"x": x, "lane": lane, "speed": speed, "accel": kw.pop("accel", 0.0),
            "y": 4.0 * lane if y is None else y, **kw}


def test_rear_end_in_one_lane() -> None:
    # 0.5 m bumper gap (rear axles 5.5 m apart), closing at 10 m/s: b_need = 10^2 / (2 * 0.5)
    log = two_car_log(car(0.0, 1, 20.0, accel=-6.0), car(5.5, 1, 10.0))
    (c,) = explain_crashes(log, CFG)
    assert c.manoeuvre == "rear-end" and c.striker == 10 and c.parties == "HDV-HDV"
    assert c.rear_saw_front
    assert c.gap == pytest.approx(0.5) and c.closing_speed == pytest.approx(10.0)
    assert c.b_need == pytest.approx(100.0)
    assert c.rear.accel == -6.0 and not c.rear.changing and np.isnan(c.change_age)


def test_new_follower_into_changer_and_its_decision() -> None:
    # The front car decided at frame 4 to move from lane 2 into lane 1 and is 1.5 m across
    # the line (y = 6.5); the lane-1 car 1 m behind its rear bumper runs into it.
    log = two_car_log(car(0.0, 1, 25.0), car(6.0, 2, 20.0, y=6.5, target_lane=1),
                      front_target_from=4)
    (c,) = explain_crashes(log, CFG)
    assert c.manoeuvre == "new follower into changer" and c.striker == 10
    assert c.front.changing and c.front.offset == pytest.approx(2.5)
    assert c.change_age == pytest.approx((FRAMES - 2 - 4) / CFG.frequency)
    assert c.decided_gap == pytest.approx(1.0) and c.decided_closing == pytest.approx(5.0)
    assert c.decided_seen  # the lane-1 car was its new follower when it decided


def test_side_impact_names_the_car_turning() -> None:
    # Bodies alongside (3 m overlap along x): the lane-2 car steering into lane 1 is the striker.
    log = two_car_log(car(0.0, 1, 22.0), car(2.0, 2, 22.0, y=6.2, target_lane=1))
    (c,) = explain_crashes(log, CFG)
    assert c.manoeuvre == "side impact, changer turning" and c.striker == 11
    assert c.gap == pytest.approx(-3.0)


def test_pile_up_into_a_wreck() -> None:
    log = two_car_log(car(0.0, 0, 15.0, style=2), car(5.8, 0, 0.0, crashed=True))
    (c,) = explain_crashes(log, CFG)
    assert c.manoeuvre == "into wreck" and c.striker == 10 and c.rear.style == "aggressive"


def test_two_changers_into_one_lane() -> None:
    log = two_car_log(car(0.0, 0, 20.0, y=1.5, target_lane=1), car(5.2, 2, 20.0, y=6.5,
                                                                     target_lane=1))
    log.arrays["target_lane"][:, 1] = 1
    (c,) = explain_crashes(log, CFG)
    assert c.manoeuvre == "two changers into one lane"


def test_needs_a_recorded_log() -> None:
    log = two_car_log(car(0.0, 1, 20.0), car(5.5, 1, 10.0))
    log.arrays = {}
    with pytest.raises(ValueError, match="record"):
        explain_crashes(log, CFG)


def test_a_car_just_across_the_line_is_still_changing() -> None:
    # Lane index already 1 (closest lane) and target lane 1, but 1.5 m off the centre:
    # the rear car is still completing its change when it hits its new leader.
    log = two_car_log(car(0.0, 1, 24.0, y=5.5), car(5.3, 1, 20.0))
    (c,) = explain_crashes(log, CFG)
    assert c.rear.changing and c.manoeuvre == "changer into new leader"


def test_age_of_the_youngest_party() -> None:
    log = two_car_log(car(0.0, 1, 20.0), car(5.5, 1, 10.0))
    log.arrays["vid"][:5, 2] = 7  # slot 2 held another vehicle until frame 4
    (c,) = explain_crashes(log, CFG)
    assert c.youngest == pytest.approx((FRAMES - 2 - 5) / CFG.frequency)
