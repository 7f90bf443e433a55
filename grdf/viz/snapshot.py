"""Top-down pictures of the road: lanes, ramp, HDVs, platoon highlighted."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from matplotlib.text import Text

from grdf.figures import png_writer
from grdf.game.coalitions import detect_subplatoons
from grdf.sim.collision import body_centres, rectangle_corners
from grdf.sim.config import RoadConfig

PLATOON_COLOUR = "#1f77b4"
# Sub-platoons (Eq. 20), front to back: the first keeps the platoon's blue.
SUBPLATOON_COLOURS = (PLATOON_COLOUR, "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b")
HDV_COLOUR = "#9e9e9e"
AGGRESSIVE_COLOUR = "#d62728"
CRASH_COLOUR = "#000000"


def draw_road(ax: Axes, road: RoadConfig, x_lo: float, x_hi: float) -> None:
    """Lane markings, the carriageway and the ramp on a matplotlib Axes (y down = right)."""
    w = road.lane_width
    n = road.lanes_count
    ax.add_patch(Rectangle((x_lo, -0.5 * w), x_hi - x_lo, n * w, color="#f2f2f2", zorder=0))
    for k in range(n + 1):
        yb = (k - 0.5) * w
        style = "-" if k in (0, n) else "--"
        ax.plot([x_lo, x_hi], [yb, yb], style, color="#606060", lw=0.8, zorder=1)
    if road.ramp:
        a, b = max(road.ramp_start, x_lo), min(road.merge_end, x_hi)
        if b > a:
            ax.add_patch(Rectangle((a, (n - 0.5) * w), b - a, w, color="#e6e0d0", zorder=0))
            ax.plot([a, b], [(n + 0.5) * w] * 2, "-", color="#606060", lw=0.8, zorder=1)
            ms, me = max(road.merge_start, x_lo), min(road.merge_end, x_hi)
            if ms < me:
                ax.plot([ms, me], [(n - 0.5) * w] * 2, ":", color="#b08020", lw=1.5, zorder=2)
            if x_lo <= road.merge_end <= x_hi:
                ax.plot([road.merge_end] * 2, [(n - 0.5) * w, (n + 0.5) * w], "-",
                        color="#b08020", lw=2.5, zorder=2)


def subplatoon_colours(arrays: dict[str, np.ndarray], platoon: np.ndarray,
                       lane_width: float = 4.0) -> list[str]:
    """Colour of each platoon member (platoon order) by its physical sub-platoon (Eq. 20)."""
    act = np.asarray(arrays["active"], dtype=bool).copy()
    act[platoon] = False
    x, y = np.asarray(arrays["x"]), np.asarray(arrays["y"])
    groups = detect_subplatoons(x[platoon], y[platoon], None, x[act], y[act], None,
                                lane_width=lane_width)
    out = [PLATOON_COLOUR] * len(platoon)
    for g, members in enumerate(groups):
        for i in members:
            out[i] = SUBPLATOON_COLOURS[g % len(SUBPLATOON_COLOURS)]
    return out


def frame_colours(arrays: dict[str, np.ndarray], sel: np.ndarray, platoon: np.ndarray,
                  aggressive: np.ndarray | None, subplatoons: bool = True) -> np.ndarray:
    """Colour of each selected vehicle slot: its sub-platoon (Eq. 20) or the platoon's colour,
    HDV grey, aggressive HDV red, crashed black."""
    is_pl = np.isin(sel, platoon)
    colours = np.where(is_pl, PLATOON_COLOUR, HDV_COLOUR).astype(object)
    if subplatoons:
        member_colour = subplatoon_colours(arrays, platoon)
        colours[is_pl] = [member_colour[int(np.flatnonzero(platoon == i)[0])]
                          for i in sel[is_pl]]
    if aggressive is not None:
        colours = np.where(~is_pl & aggressive[sel], AGGRESSIVE_COLOUR, colours)
    act = np.asarray(arrays["active"], dtype=bool)
    crashed = np.asarray(arrays.get("crashed", np.zeros_like(act)), dtype=bool)[sel]
    return np.where(crashed, CRASH_COLOUR, colours)


class RoadView:
    """One Axes showing the road and, frame after frame, the vehicles on it.

    The road is drawn once over ``x_extent``; :meth:`show` moves a pool of body polygons
    and platoon labels to the vehicles of one time step and sets the window, so an
    animation redraws no road and creates no artists after its first frames."""

    def __init__(self, ax: Axes, road: RoadConfig, x_extent: tuple[float, float],
                 rear_overhang: float = 1.0, subplatoons: bool = True) -> None:
        self.ax, self.road = ax, road
        self.rear_overhang, self.subplatoons = rear_overhang, subplatoons
        self._bodies: list[Polygon] = []
        self._labels: list[Text] = []
        draw_road(ax, road, *x_extent)
        n_lanes = road.lanes_count + (1 if road.ramp else 0)
        ax.set_ylim((n_lanes - 0.5) * road.lane_width, -0.5 * road.lane_width)
        ax.set_aspect("equal")
        ax.set_yticks([])

    def _pool(self, n_bodies: int, n_labels: int) -> None:
        """At least this many body polygons and labels on the Axes."""
        while len(self._bodies) < n_bodies:
            body = Polygon(np.zeros((4, 2)), closed=True, edgecolor="k", lw=0.4, zorder=3)
            self.ax.add_patch(body)
            self._bodies.append(body)
        while len(self._labels) < n_labels:
            self._labels.append(self.ax.text(0.0, 0.0, "", ha="center", va="center",
                                             fontsize=5, color="w", zorder=4))

    def show(self, arrays: dict[str, np.ndarray], platoon: np.ndarray,
             aggressive: np.ndarray | None, x_range: tuple[float, float]) -> None:
        """The vehicles of one time step (arrays over vehicle slots) in window ``x_range``."""
        act = np.asarray(arrays["active"], dtype=bool)
        x = np.asarray(arrays["x"])
        lo, hi = x_range
        sel = np.flatnonzero(act & (x > lo - 10) & (x < hi + 10))
        colours = frame_colours(arrays, sel, platoon, aggressive, self.subplatoons)
        length = np.asarray(arrays.get("length", np.full(act.shape, 5.0)))[sel]
        width = np.asarray(arrays.get("width", np.full(act.shape, 2.0)))[sel]
        heading = np.asarray(arrays["heading"])[sel]
        cx, cy = body_centres(x[sel], np.asarray(arrays["y"])[sel], heading, length,
                              np.full(sel.size, self.rear_overhang))
        corners = rectangle_corners(cx, cy, heading, length, width)
        members = [(k, int(np.flatnonzero(platoon == i)[0])) for k, i in enumerate(sel)
                   if i in platoon]
        self._pool(sel.size, len(members))
        for k, body in enumerate(self._bodies):
            body.set_visible(k < sel.size)
            if k < sel.size:
                body.set_xy(corners[k])
                body.set_facecolor(colours[k])
        for j, label in enumerate(self._labels):
            label.set_visible(j < len(members))
            if j < len(members):
                k, member = members[j]
                label.set_position((cx[k], cy[k]))
                label.set_text(str(member))
        self.ax.set_xlim(lo, hi)


def draw_frame(
    ax: Axes,
    road: RoadConfig,
    arrays: dict[str, np.ndarray],
    platoon: np.ndarray,
    aggressive: np.ndarray | None,
    x_range: tuple[float, float],
    rear_overhang: float = 1.0,
    subplatoons: bool = True,
) -> None:
    """Road and vehicles of one time step (arrays over vehicle slots) on an Axes; with
    ``subplatoons`` each physical sub-platoon (Eq. 20) of the platoon has its own colour."""
    view = RoadView(ax, road, x_range, rear_overhang, subplatoons)
    view.show(arrays, platoon, aggressive, x_range)


LEGEND = ("platoon (0 = leader; sub-platoons blue, green, purple, ...), HDVs (grey), "
          "aggressive HDVs (red), crashed (black)")


def snapshot_figure(
    road: RoadConfig,
    arrays: dict[str, np.ndarray],
    platoon: np.ndarray,
    aggressive: np.ndarray | None = None,
    time: float | None = None,
    x_range: tuple[float, float] | None = None,
    rear_overhang: float = 1.0,
) -> Figure:
    """Top-down snapshot of one time step (arrays over vehicle slots), equal metres on both
    axes; by default 120 m behind to 180 m ahead of the leader."""
    if x_range is None:
        xc = float(np.asarray(arrays["x"])[platoon[0]])
        x_range = (xc - 120.0, xc + 180.0)
    n_lanes = road.lanes_count + (1 if road.ramp else 0)
    width = 12.0  # [in]
    road_height = 0.95 * width * n_lanes * road.lane_width / (x_range[1] - x_range[0])
    fig = Figure(figsize=(width, road_height + 0.9), dpi=150)
    FigureCanvasAgg(fig)  # a canvas that renders (draw, buffer_rgba)
    ax = fig.add_subplot(1, 1, 1)
    draw_frame(ax, road, arrays, platoon, aggressive, x_range, rear_overhang)
    ax.set_xlabel("x [m]")
    title = LEGEND if time is None else f"t = {time:.1f} s — " + LEGEND
    ax.set_title(title, fontsize=8)
    fig.tight_layout()
    return fig


snapshot_png = png_writer(snapshot_figure)
