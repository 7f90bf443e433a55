"""Heat map of the driving risk field over the road (the paper's risk-field figure)."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike

from grdf.errors import ConfigError, check_range
from grdf.figures import png_writer
from grdf.risk.field import RiskFieldParams, field_at, field_normaliser

__all__ = ["plot_risk_field", "risk_field_figure"]

PLATOON_FACE = "tab:cyan"  # platoon vehicles
OTHER_FACE = "lightgrey"  # every other vehicle


def _field_grid(xs: np.ndarray, ys: np.ndarray, pos: np.ndarray, vel: np.ndarray,
                offset: np.ndarray, ego_vel: ArrayLike, prm: RiskFieldParams,
                log_scale: bool) -> tuple[np.ndarray, str]:
    """The summed field on the grid xs x ys over the r_ris normaliser (log10 if asked), and
    its colour-bar label."""
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    e = field_at(pts, pos, vel, ego_vel, prm, reduce="sum", obj_centre_offset=offset)
    z = (e / field_normaliser(prm)).reshape(gy.shape)
    label = "risk field E / E(d_min, v_max)"
    if log_scale:
        z = np.log10(np.maximum(z, 1e-6))
        label = "log10 " + label
    return z, label


def _draw_lanes_and_bodies(ax: Any, lanes_count: int, lane_width: float, pos: np.ndarray,
                           length: np.ndarray, width: np.ndarray, mask: np.ndarray,
                           rear_overhang: float) -> None:
    """Lane lines (white) and one rectangle per vehicle body, the platoon's highlighted."""
    for k in range(lanes_count + 1):
        yk = (k - 0.5) * lane_width
        style = "-" if k in (0, lanes_count) else "--"
        ax.axhline(yk, color="white", lw=1.0, ls=style, alpha=0.8)
    for i in range(pos.shape[0]):  # drawing only: one patch per vehicle
        rect = Rectangle(
            (pos[i, 0] - rear_overhang, pos[i, 1] - 0.5 * width[i]),
            length[i],
            width[i],
            facecolor=PLATOON_FACE if mask[i] else OTHER_FACE,
            edgecolor="blue" if mask[i] else "black",
            lw=1.5 if mask[i] else 0.8,
            zorder=3,
        )
        ax.add_patch(rect)


def risk_field_figure(
    obj_pos: ArrayLike,
    obj_vel: ArrayLike,
    obj_length: float | ArrayLike,
    obj_width: float | ArrayLike,
    platoon_mask: ArrayLike,
    lanes_count: int,
    lane_width: float,
    x_range: tuple[float, float],
    ego_vel: ArrayLike,
    params: RiskFieldParams | None = None,
    resolution: float = 0.5,
    include_platoon_sources: bool = True,
    log_scale: bool = True,
    title: str | None = None,
) -> Figure:
    """Heat map of the summed, normalised risk field with lanes and vehicles, as a Figure.

    ``obj_pos`` (N, 2) are reference points (rear axles); each body is drawn from
    ``x - rear_overhang`` over ``obj_length`` and centred on ``y``.  The field source sits at
    the body centre ``x + length/2 - rear_overhang``.  ``platoon_mask`` (N,) marks platoon
    vehicles (highlighted; excluded as field sources when ``include_platoon_sources`` is
    False).  ``ego_vel`` (2,) is the observer velocity (e.g. the leader's).  The colour shows
    the field divided by the r_ris normaliser (log10 when ``log_scale``).  ``resolution`` [m] is
    the grid step.  Both axes are in metres at the same scale (a 5 m x 2 m car is drawn 2.5
    times longer than wide).
    """
    prm = RiskFieldParams() if params is None else params
    pos, vel, length, width, mask = _objects(obj_pos, obj_vel, obj_length, obj_width,
                                             platoon_mask)  # fmt: skip
    check_range("lanes_count", lanes_count, 1, 8)
    check_range("lane_width", lane_width, 0.0, None, low_open=True)
    check_range("resolution", resolution, 0.0, None, low_open=True)
    x0, x1 = float(x_range[0]), float(x_range[1])
    if not x1 > x0:
        raise ConfigError("x_range", x_range, "x_range[1] > x_range[0]")

    y0 = -0.5 * lane_width
    y1 = (lanes_count - 0.5) * lane_width
    xs = np.arange(x0, x1 + 0.5 * resolution, resolution)
    ys = np.arange(y0, y1 + 0.5 * resolution, resolution)
    src = np.ones(mask.size, dtype=bool) if include_platoon_sources else ~mask
    offset = 0.5 * length - prm.rear_overhang
    z, label = _field_grid(xs, ys, pos[src], vel[src], offset[src], ego_vel, prm, log_scale)

    fig = Figure(figsize=_road_figsize(x1 - x0, y1 - y0), dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    mesh = ax.pcolormesh(xs, ys, z, shading="nearest", cmap="inferno")
    fig.colorbar(mesh, ax=ax, label=label, orientation="horizontal", shrink=0.5, aspect=40)
    _draw_lanes_and_bodies(ax, lanes_count, lane_width, pos, length, width, mask,
                           prm.rear_overhang)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y1, y0)  # lane 0 (leftmost) on top
    ax.set_aspect("equal")  # metres on both axes at one scale: bodies keep their shape
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or "Driving risk field (platoon highlighted)")
    return fig


def _objects(obj_pos: ArrayLike, obj_vel: ArrayLike, obj_length: float | ArrayLike,
             obj_width: float | ArrayLike, platoon_mask: ArrayLike
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The objects as (N, 2) positions and velocities and (N,) lengths, widths and mask."""
    pos = np.asarray(obj_pos, dtype=np.float64).reshape(-1, 2)
    vel = np.asarray(obj_vel, dtype=np.float64).reshape(-1, 2)
    n = pos.shape[0]
    if vel.shape[0] != n:
        raise ConfigError("obj_vel", vel.shape, f"shape ({n}, 2) like obj_pos")
    length = np.broadcast_to(np.asarray(obj_length, dtype=np.float64), (n,))
    width = np.broadcast_to(np.asarray(obj_width, dtype=np.float64), (n,))
    mask = np.broadcast_to(np.asarray(platoon_mask, dtype=bool), (n,))
    return pos, vel, length, width, mask


def _road_figsize(x_span: float, y_span: float) -> tuple[float, float]:
    """Figure size [in] of a road strip drawn at one scale on both axes, plus room for
    title, x label and a horizontal colour bar."""
    width = max(6.0, min(16.0, x_span / 12.0))
    return width, 0.9 * width * y_span / x_span + 1.6


plot_risk_field = png_writer(risk_field_figure)
