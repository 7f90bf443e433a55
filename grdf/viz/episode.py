"""Pictures of a whole episode: the paper's scenario slices, and an animation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from grdf.figures import png_writer
from grdf.run_files import replacing
from grdf.sim.config import RoadConfig
from grdf.sim.episode import DECISIONS, EpisodeLog, decided_at
from grdf.viz.snapshot import LEGEND, RoadView, draw_frame


def _frame(log: EpisodeLog, k: int) -> dict[str, np.ndarray]:
    return {name: arr[k] for name, arr in log.arrays.items()}


def _save_gif(anim: FuncAnimation, path: str | Path, fps: int) -> Path:
    """Write an animation as a GIF (its directory created) and return its path."""
    path = Path(path)
    with replacing(path) as tmp:
        anim.save(str(tmp), writer=PillowWriter(fps=fps))
    return path


def _x_extent(log: EpisodeLog, window: tuple[float, float]) -> tuple[float, float]:
    """[m] the stretch of road an animation following the leader ever shows."""
    lead = log.arrays["x"][:, log.platoon[0]]
    return float(lead.min()) + window[0] - 20.0, float(lead.max()) + window[1] + 20.0


def keep_configurations(log: EpisodeLog, controller: object) -> EpisodeLog:
    """Store what a reorganising controller asked for in ``log.extra["configurations"]``
    ((time, configuration name, phase) per decision), for the pictures' labels."""
    log.extra[DECISIONS] = [(d.time, d.name, d.phase)
                            for d in getattr(controller, "decisions", [])]
    return log


def configuration_at(log: EpisodeLog, t: float) -> str:
    """The configuration the method had asked for at ``t`` and the lower layer's phase
    (from ``log.extra["configurations"]``: (time, name, phase) rows), or "" without them."""
    names, phases = decided_at(log, np.array([t]))
    return f"{names[0]} {phases[0]}" if names[0] else ""


SLICE_EVENTS = ("cut_in", "hard_brake", "collision")  # the first of each kind gets a slice


def first_reorganisation(log: EpisodeLog) -> float | None:
    """[s] when a reorganising method first asked for a configuration other than the one it
    started with (``log.extra[DECISIONS]``); None if it never did, or for other methods."""
    rows = list(log.extra.get(DECISIONS, ()))
    changed = [r[0] for r in rows if r[1] != rows[0][1]]
    return float(changed[0]) if changed else None


def slice_times(log: EpisodeLog, n: int = 5) -> np.ndarray:
    """Default slice times: ``n`` evenly spaced, plus the first of each of
    :data:`SLICE_EVENTS` and the first reorganisation (:func:`first_reorganisation`)."""
    t = list(np.linspace(0.0, float(log.time[-1]), n))
    for kind in SLICE_EVENTS:
        ev = [e.time for e in log.events if e.kind == kind]
        if ev:
            t.append(ev[0])
    split = first_reorganisation(log)
    if split is not None:
        t.append(split)
    return np.unique(np.round(np.array(t), 2))


def scenario_slices_figure(
    road: RoadConfig,
    log: EpisodeLog,
    times: np.ndarray | None = None,
    aggressive: np.ndarray | None = None,
    window: tuple[float, float] = (-100.0, 150.0),
) -> Figure:
    """The paper-style scenario slice diagram: one road strip per time (the recorded step
    nearest to it), stacked, each from ``window`` around the platoon's leader."""
    times = slice_times(log) if times is None else np.asarray(times, dtype=float)
    n_lanes = road.lanes_count + (1 if road.ramp else 0)
    fig = Figure(figsize=(12, (0.22 * n_lanes + 0.3) * times.size + 0.6), dpi=130)
    FigureCanvasAgg(fig)  # a canvas that renders (draw, buffer_rgba)
    axes = fig.subplots(times.size, 1, squeeze=False)[:, 0]
    for ax, t in zip(axes, times):
        k = int(np.argmin(np.abs(log.time - t)))
        xc = float(log.arrays["x"][k, log.platoon[0]])
        draw_frame(ax, road, _frame(log, k), log.platoon, aggressive,
                   (xc + window[0], xc + window[1]))
        asked = configuration_at(log, float(log.time[k]))
        label = f"t = {log.time[k]:.1f} s" + (f"\n{asked}" if asked else "")
        ax.set_ylabel(label, rotation=0, ha="right", va="center", fontsize=8)
    axes[-1].set_xlabel("x [m]")
    fig.suptitle(f"{log.controller}, seed {log.seed}: " + LEGEND, fontsize=8)
    fig.tight_layout()
    return fig


scenario_slices_png = png_writer(scenario_slices_figure)


# [-] frames a GIF holds at most: matplotlib's PillowWriter keeps every frame in memory until
# it writes the file (about 0.9 MB each at the animation's size), so a one-hour episode at
# 10 fps (every 2nd of its 54,000 steps at 15 Hz: 27,000 frames) would need some 25 GB. A
# longer episode is drawn every k-th recorded step instead, and plays faster than real time.
MAX_GIF_FRAMES = 1500
GIF_FPS = 10  # [frames/s] of grdf simulate's animation


def gif_stride(times: np.ndarray, fps: int, max_frames: int = MAX_GIF_FRAMES) -> int:
    """[-] every how many recorded steps (at ``times`` [s]) :func:`animation_gif` draws a
    frame: ``fps`` frames per simulated second, or fewer so that it draws at most
    ``max_frames``."""
    dt = float(np.diff(times).mean()) if times.size > 1 else 1.0
    stride = max(1, int(round(1.0 / (fps * dt))))
    return max(stride, -(-times.size // max_frames))


def animation_gif(
    path: str | Path,
    road: RoadConfig,
    log: EpisodeLog,
    aggressive: np.ndarray | None = None,
    fps: int = GIF_FPS,
    window: tuple[float, float] = (-100.0, 150.0),
    max_frames: int = MAX_GIF_FRAMES,
) -> Path:
    """Write the episode as an animated GIF following the platoon's leader (every
    :func:`gif_stride`-th recorded step)."""
    ks = np.arange(0, log.time.size, gif_stride(log.time, fps, max_frames))
    n_lanes = road.lanes_count + (1 if road.ramp else 0)
    fig = Figure(figsize=(10, 0.45 * n_lanes + 1.0), dpi=90)
    view = RoadView(fig.add_subplot(1, 1, 1), road, _x_extent(log, window))

    def update(i: int) -> list:
        k = int(ks[i])
        xc = float(log.arrays["x"][k, log.platoon[0]])
        view.show(_frame(log, k), log.platoon, aggressive, (xc + window[0], xc + window[1]))
        asked = configuration_at(log, float(log.time[k]))
        view.ax.set_title(f"t = {log.time[k]:.1f} s — {log.controller}"
                          + (f" — configuration {asked}" if asked else ""), fontsize=8)
        return []

    return _save_gif(FuncAnimation(fig, update, frames=ks.size, blit=False), path, fps)


def comparison_gif(
    path: str | Path,
    road: RoadConfig,
    logs: list[EpisodeLog],
    aggressive: list[np.ndarray | None] | None = None,
    fps: int = 5,
    window: tuple[float, float] = (-100.0, 150.0),
    dpi: int = 72,
    max_frames: int = MAX_GIF_FRAMES,
) -> Path:
    """Write several episodes (e.g. methods on one seed) as one animated GIF, one road strip
    per episode, each following its leader; an episode that ended early stays on its last
    frame. ``fps`` frames per simulated second, or ``max_frames`` evenly spaced ones."""
    aggressive = aggressive or [None] * len(logs)
    t_end = max(float(log.time[-1]) for log in logs)
    times = np.arange(0.0, t_end + 1e-9, 1.0 / fps)
    if times.size > max_frames:
        times = np.linspace(0.0, t_end, max_frames)
    n_lanes = road.lanes_count + (1 if road.ramp else 0)
    fig = Figure(figsize=(9, (0.12 * n_lanes + 0.25) * len(logs) + 0.4), dpi=dpi)
    axes = fig.subplots(len(logs), 1, squeeze=False)[:, 0]
    views = [RoadView(ax, road, _x_extent(log, window)) for ax, log in zip(axes, logs)]
    for ax, log in zip(axes, logs):
        ax.set_ylabel(log.controller, rotation=0, ha="right", va="center", fontsize=7)
        ax.set_xticks([])

    def update(i: int) -> list:
        for view, log, agg in zip(views, logs, aggressive):
            k = int(np.argmin(np.abs(log.time - times[i])))
            xc = float(log.arrays["x"][k, log.platoon[0]])
            view.show(_frame(log, k), log.platoon, agg, (xc + window[0], xc + window[1]))
        axes[0].set_title(f"seed {logs[0].seed}, t = {times[i]:.1f} s", fontsize=8)
        return []

    return _save_gif(FuncAnimation(fig, update, frames=times.size, blit=False), path, fps)
