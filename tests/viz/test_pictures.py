"""Snapshots, scenario slices and animations show the recorded road, vehicle by vehicle."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from PIL import Image

from grdf.cli import main
from grdf.sim.episode import DECISIONS, EpisodeLog, run_episode
from grdf.sim.events import Event
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator
from grdf.viz.episode import (
    animation_gif,
    comparison_gif,
    first_reorganisation,
    gif_stride,
    scenario_slices_figure,
    slice_times,
)
from grdf.viz.snapshot import (
    AGGRESSIVE_COLOUR,
    CRASH_COLOUR,
    HDV_COLOUR,
    PLATOON_COLOUR,
    RoadView,
    snapshot_figure,
    snapshot_png,
)

# every vehicle of the scenarios is a 5 m x 2 m body whose rear axle is 1 m from its rear
BODY = np.array([[-1.0, -1.0], [-1.0, 1.0], [4.0, 1.0], [4.0, -1.0]])  # [m] in the body frame


def _corners(x: float, y: float, psi: float) -> np.ndarray:
    """Road-frame corners (4, 2) of the body with rear axle (x, y) and heading psi."""
    c, s = math.cos(psi), math.sin(psi)
    return np.column_stack([x + BODY[:, 0] * c - BODY[:, 1] * s,
                            y + BODY[:, 0] * s + BODY[:, 1] * c])  # fmt: skip


def _polygons(fig: Figure, ax_index: int = 0) -> list[Polygon]:
    return [p for p in fig.axes[ax_index].patches if isinstance(p, Polygon)]


def _drawn_body(polys: list[Polygon], corners: np.ndarray) -> Polygon:
    """The polygon drawn with these corners (in any order); fails if there is none."""
    key = np.sort(np.round(corners, 6), axis=0)
    hits = [p for p in polys if p.get_xy().shape[0] >= 4
            and np.allclose(np.sort(p.get_xy()[:4], axis=0), key, atol=1e-6)]  # fmt: skip
    assert len(hits) == 1, (corners, len(hits))
    return hits[0]


@pytest.fixture(scope="module")
def cut_in_log() -> tuple[EpisodeLog, np.ndarray]:
    """A 6 s cut-in episode with platoon, normal, aggressive and crashed vehicles at its end."""
    cfg = scenario_config("cut-in", duration=6.0)
    sim = Simulator(cfg)
    log = run_episode(sim, ReferenceController(), seed=3)
    return log, sim.v.style == 2


def test_snapshot_draws_every_vehicle_in_the_window_in_its_colour(cut_in_log) -> None:
    log, aggressive = cut_in_log
    k = log.time.size - 1
    frame = {name: arr[k].copy() for name, arr in log.arrays.items()}
    road = scenario_config("cut-in").road
    x_lead = float(frame["x"][log.platoon[0]])
    lo, hi = x_lead - 120.0, x_lead + 180.0  # the default window
    # wrecks are cleared after a few seconds, so the frame may hold none: mark the first
    # human-driven car in the window crashed (the picture, not the simulation, is tested)
    hdv = [i for i in np.flatnonzero(frame["active"]) if i not in log.platoon
           and lo + 5.0 < frame["x"][i] < hi - 5.0]  # fmt: skip
    frame["crashed"][hdv[0]] = True
    fig = snapshot_figure(road, frame, log.platoon, aggressive, float(log.time[k]))
    polys = _polygons(fig)
    # every active vehicle whose body reaches into the window, at its pose, in its colour
    want = [i for i in np.flatnonzero(frame["active"])
            if frame["x"][i] + 4.0 > lo and frame["x"][i] - 1.0 < hi]  # fmt: skip
    classes = set()
    for i in want:
        body = _drawn_body(polys, _corners(frame["x"][i], frame["y"][i], frame["heading"][i]))
        colour = (CRASH_COLOUR if frame["crashed"][i] else PLATOON_COLOUR if i in log.platoon
                  else AGGRESSIVE_COLOUR if aggressive[i] else HDV_COLOUR)  # fmt: skip
        assert to_hex(body.get_facecolor()) == colour, i
        classes.add(colour)
    assert classes == {CRASH_COLOUR, PLATOON_COLOUR, AGGRESSIVE_COLOUR, HDV_COLOUR}
    in_window = [p for p in polys if p.get_xy()[:, 0].max() > lo and p.get_xy()[:, 0].min() < hi]
    assert len(in_window) == len(want)  # and nothing else
    assert fig.axes[0].get_title().startswith(f"t = {log.time[k]:.1f} s")
    # metres at one scale on screen, and the leader's body is filled with the platoon colour
    # (probed 1 m ahead of its rear bumper, clear of its edge and of its label)
    fig.canvas.draw()
    ax = fig.axes[0]
    (x0, y0), (x1, y1) = ax.transData.transform([[lo + 10.0, 0.0], [lo + 30.0, 8.0]])
    assert abs(x1 - x0) / abs(y1 - y0) == pytest.approx(20.0 / 8.0, rel=1e-6)
    assert isinstance(fig.canvas, FigureCanvasAgg)
    img = np.asarray(fig.canvas.buffer_rgba())
    px, py = ax.transData.transform((x_lead, float(frame["y"][log.platoon[0]])))
    assert to_hex(img[int(img.shape[0] - py), int(px)] / 255.0) == PLATOON_COLOUR


def test_a_road_view_reused_frame_after_frame_shows_only_the_current_vehicles(cut_in_log) -> None:
    # Animations move one pool of polygons from frame to frame: after a crowded frame, a frame
    # with fewer vehicles in the window must show exactly its own bodies, at their poses.
    log, aggressive = cut_in_log
    road = scenario_config("cut-in").road
    fig = Figure()
    view = RoadView(fig.add_subplot(1, 1, 1), road, (-500.0, 1500.0))
    x_lead = float(log.arrays["x"][-1, log.platoon[0]])
    wide, narrow = (x_lead - 150.0, x_lead + 250.0), (x_lead - 20.0, x_lead + 30.0)
    frame = {name: arr[-1] for name, arr in log.arrays.items()}
    view.show(frame, log.platoon, aggressive, wide)
    view.show(frame, log.platoon, aggressive, narrow)
    shown = [p for p in _polygons(fig) if p.get_visible()]
    lo, hi = narrow
    want = [i for i in np.flatnonzero(frame["active"])
            if lo - 10.0 < frame["x"][i] < hi + 10.0]  # fmt: skip
    assert 3 <= len(want) < sum(1 for p in _polygons(fig))  # the pool holds more than shown
    assert len(shown) == len(want)
    for i in want:
        _drawn_body(shown, _corners(frame["x"][i], frame["y"][i], frame["heading"][i]))
    labels = sorted(t.get_text() for t in fig.axes[0].texts if t.get_visible())
    assert labels == [str(m) for m in range(len(log.platoon))]
    assert fig.axes[0].get_xlim() == pytest.approx(narrow)


def test_comparison_gif_runs_to_the_longest_episode(tmp_path: Path) -> None:
    cfg = scenario_config("hard-brake", duration=3.0)
    long_log = run_episode(Simulator(cfg), ReferenceController(), seed=1)
    short_cfg = scenario_config("hard-brake", duration=1.0)
    short_log = run_episode(Simulator(short_cfg), ReferenceController(), seed=1)
    gif = comparison_gif(tmp_path / "c.gif", cfg.road, [short_log, long_log], fps=5)
    with Image.open(gif) as im:  # frames at 0, 0.2, ..., 3.0 s, 200 ms each
        assert im.format == "GIF" and im.n_frames == 16
        assert im.info["duration"] == 200


def test_slices_show_each_time_around_the_leader(tmp_path: Path) -> None:
    cfg = scenario_config("hard-brake", duration=6.0)
    log = run_episode(Simulator(cfg), ReferenceController(), seed=2)
    # a collision at 4.2 s (added to the log: the rule, not the traffic, is tested) gets a slice
    log.events.append(Event(4.2, "collision", int(log.platoon[0]), -1, "test"))
    t = slice_times(log, 3)
    collisions = [e.time for e in log.events if e.kind == "collision"]
    brakes = [e.time for e in log.events if e.kind == "hard_brake"]
    assert len(brakes) == 1  # the scenario's one hard brake, at 77/15 s (5.13 s) for seed 2
    np.testing.assert_allclose(t, sorted({0.0, 3.0, round(collisions[0], 2), 5.13, 6.0}))
    fig = scenario_slices_figure(cfg.road, log, t)
    assert len(fig.axes) == t.size
    for a, ti in enumerate(t):
        k = int(np.argmin(np.abs(log.time - ti)))  # the recorded step nearest the slice time
        ax = fig.axes[a]
        assert ax.get_ylabel() == f"t = {log.time[k]:.1f} s"
        x_lead = float(log.arrays["x"][k, log.platoon[0]])
        assert ax.get_xlim() == pytest.approx((x_lead - 100.0, x_lead + 150.0))
        for i in log.platoon:  # the platoon at that step, in the platoon colour
            body = _drawn_body(_polygons(fig, a), _corners(log.arrays["x"][k, i],
                               log.arrays["y"][k, i], log.arrays["heading"][k, i]))  # fmt: skip
            assert to_hex(body.get_facecolor()) == PLATOON_COLOUR
    # the animation: one frame per round(15 Hz / 4 fps) = 4 steps, 250 ms each
    gif = animation_gif(tmp_path / "a.gif", cfg.road, log, fps=4)
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == math.ceil(log.time.size / 4)
        assert im.info["duration"] == 250


def _count_colour(png: Path, colour: str) -> int:
    img = np.round(mpimg.imread(png)[..., :3] * 255).astype(int)
    want = np.round(np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)]))
    return int(np.all(img == want, axis=-1).sum())


def test_simulate_writes_snapshot_and_slices_that_show_the_platoon(tmp_path: Path) -> None:
    png, sl = tmp_path / "a.png", tmp_path / "s.png"
    assert main(["simulate", "--scenario", "cut-in", "--duration", "4", "--png", str(png),
                 "--slices", str(sl)]) == 0
    one = _count_colour(snapshot_png(
        tmp_path / "b.png", scenario_config("cut-in").road,
        {"active": np.ones(1, bool), "x": np.zeros(1), "y": np.zeros(1), "heading": np.zeros(1)},
        np.array([0])), PLATOON_COLOUR)  # one CAV body drawn alone, at the same scale
    assert one > 150
    # the snapshot shows the three CAVs (their labels 0, 1, 2 cover a few pixels each)
    assert _count_colour(png, PLATOON_COLOUR) == pytest.approx(3 * one, rel=0.15)
    # five slices of three CAVs; a body at >= 5.2 px/m (>= 10 in of axes at 130 dpi for
    # 250 m) has >= 24 x 8 px of fill less its label
    assert _count_colour(sl, PLATOON_COLOUR) >= 5 * 3 * 160


def test_slices_and_animation_name_the_asked_configuration(tmp_path: Path) -> None:
    cfg = scenario_config("free", duration=3.0)
    log = run_episode(Simulator(cfg), ReferenceController(), seed=0)
    log.extra["configurations"] = [(0.0, "(0,1,2)", "hold"), (1.2, "(0)(1,2)", "split")]
    fig = scenario_slices_figure(cfg.road, log, np.array([0.0, 1.0, 1.2, 3.0]))
    labels = [ax.get_ylabel().split("\n")[1] for ax in fig.axes]
    assert labels == ["(0,1,2) hold", "(0,1,2) hold", "(0)(1,2) split", "(0)(1,2) split"]


def test_slices_add_the_first_reorganisation(tmp_path: Path) -> None:
    """A reorganising method's first change of configuration gets a slice, labelled with
    what it asked for; one that never changes adds none."""
    cfg = scenario_config("free", duration=4.0)
    log = run_episode(Simulator(cfg), ReferenceController(), seed=0)
    log.extra[DECISIONS] = [(0.0, "(0,1,2)", "hold"), (0.4, "(0,1,2)", "hold"),
                            (1.6, "(0)(1,2)", "split"), (2.0, "(0,1,2)", "merge")]
    assert first_reorganisation(log) == 1.6
    np.testing.assert_allclose(slice_times(log, 3), [0.0, 1.6, 2.0, 4.0])
    fig = scenario_slices_figure(cfg.road, log, slice_times(log, 3))
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "t = 0.0 s\n(0,1,2) hold", "t = 1.6 s\n(0)(1,2) split", "t = 2.0 s\n(0,1,2) merge",
        "t = 4.0 s\n(0,1,2) merge"]
    log.extra[DECISIONS] = [(0.0, "(0,1,2)", "hold"), (0.4, "(0,1,2)", "hold")]
    assert first_reorganisation(log) is None
    np.testing.assert_allclose(slice_times(log, 3), [0.0, 2.0, 4.0])


def test_simulate_draws_the_slices_at_the_times_asked(tmp_path: Path) -> None:
    sl = tmp_path / "s.png"
    assert main(["simulate", "--scenario", "free", "--duration", "3", "--slices", str(sl),
                 "--slice-times", "2.5,0.5,1"]) == 0
    with Image.open(sl) as im:  # three strips: the figure's height for three times
        height = im.size[1]
    assert main(["simulate", "--scenario", "free", "--duration", "3", "--slices", str(sl),
                 "--slice-times", "1"]) == 0
    with Image.open(sl) as im:
        one = im.size[1]
    # (0.22 * 3 lanes + 0.3) in per strip + 0.6 in, at 130 dpi
    assert height - one == pytest.approx(2 * 0.96 * 130, abs=2)


def test_a_long_episode_is_drawn_in_at_most_max_frames(tmp_path: Path) -> None:
    """PillowWriter holds every frame in memory: a one-hour episode at 15 Hz (54,001
    recorded steps) is drawn every ceil(54001 / 1500) = 37th step, a 40 s one every
    round(15 / 10) = 2nd as before; a short episode under a small cap keeps to it."""
    hour = np.arange(54_001) / 15.0
    assert gif_stride(hour, 10) == 37 and gif_stride(hour, 10, 10**6) == 2
    assert gif_stride(np.arange(601) / 15.0, 10) == 2
    cfg = scenario_config("free", duration=2.0)
    log = run_episode(Simulator(cfg), ReferenceController(), seed=0)  # 31 recorded steps
    with Image.open(animation_gif(tmp_path / "a.gif", cfg.road, log, fps=15, max_frames=8)) as im:
        assert im.n_frames == 8  # every ceil(31 / 8) = 4th step: 0, 4, ..., 28
    with Image.open(comparison_gif(tmp_path / "c.gif", cfg.road, [log], fps=5,
                                   max_frames=4)) as im:
        assert im.n_frames == 4  # 11 frames at 5 fps, evenly spaced down to 4
