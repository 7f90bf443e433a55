"""Prediction of the surrounding vehicles for the lattice planner: constant acceleration
along the road, lane changes ending on the next centre line, inflated bounding boxes."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from grdf.planning.types import EPS, FrenetState, LatticeParams, Surroundings


def predict_constant_accel(
    x: np.ndarray, vx: np.ndarray, ax: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, speeds and accelerations (K, N) with constant accel, speed clipped >= 0
    (one compiled loop, :func:`grdf.planning.prediction_kernel.constant_accel_loop`, for
    1-D inputs when numba is there: the same doubles as
    :func:`predict_constant_accel_numpy`)."""
    from grdf import jit

    cols = [np.asarray(a, dtype=float) for a in (x, vx, ax, t)]
    if not (jit.JIT and all(c.ndim == 1 for c in cols) and cols[0].shape == cols[1].shape
            == cols[2].shape):
        return predict_constant_accel_numpy(x, vx, ax, t)
    from grdf.planning.prediction_kernel import constant_accel_loop

    out = constant_accel_loop(cols[0], cols[1], cols[2], cols[3], EPS)
    return out[0], out[1], out[2]


def predict_constant_accel_numpy(
    x: np.ndarray, vx: np.ndarray, ax: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`predict_constant_accel` in NumPy steps (its reference)."""
    v0 = np.maximum(vx, 0.0)[None, :]
    a = np.asarray(ax, dtype=float)[None, :]
    # time at which a braking vehicle stops; it then stays put (no reversing)
    t_stop = np.where(a < 0.0, v0 / np.maximum(-a, EPS), np.inf)
    te = np.minimum(t[:, None], t_stop)
    pos = x[None, :] + v0 * te + 0.5 * a * te * te
    vel = np.maximum(v0 + a * te, 0.0)
    acc = np.where(t[:, None] < t_stop, a, 0.0)
    return pos, vel, acc


def drop_followers(state: FrenetState, others: Surroundings, p: LatticeParams) -> Surroundings:
    """Drop vehicles behind the ego that overlap it laterally now (its own followers)."""
    front_o = others.x - p.rear_overhang + others.length
    behind = front_o < state.s - p.rear_overhang
    lat_overlap = np.abs(others.y - state.d) < 0.5 * (others.width + p.ego_width) + p.margin_lat
    drop = behind & lat_overlap
    if not drop.any():
        return others
    keep = (~drop).nonzero()[0]
    return others.select(keep)


class Boxes(NamedTuple):
    """Predicted axis-aligned bounding boxes of N vehicles on K time samples."""

    cx: np.ndarray  # [m] (K, N) centre along the road
    cy: np.ndarray  # [m] (K, N) centre across the road
    hx: np.ndarray  # [m] (K, N) or (N,) half extent along the road
    hy: np.ndarray  # [m] (K, N) or (N,) half extent across the road
    v_end: np.ndarray | None = None  # [m/s] (N,) predicted speed at the last sample

    def select(self, idx: np.ndarray) -> Boxes:
        """The boxes of the vehicles idx."""
        v_end = None if self.v_end is None else self.v_end[idx]
        return Boxes(self.cx[:, idx], self.cy[:, idx], self.hx[..., idx], self.hy[..., idx], v_end)


def predict_lateral(
    y: np.ndarray, vy: np.ndarray, t: np.ndarray, p: LatticeParams
) -> tuple[np.ndarray, np.ndarray]:
    """Predicted lateral positions (K, N), and whether each is still drifting (K, N).

    A vehicle moving sideways is changing lanes (or correcting inside its lane): it
    drifts at its current lateral speed until it reaches the next lane centre in its
    direction of motion, and stays there (a lane change ends on a centre line; the
    simulator's drivers and the CAVs steer onto it).  A vehicle within
    ``lane_centre_tol`` of a centre and moving away from it is taken to be wobbling
    around it (no drift).  The displacement is also capped at ``lateral_prediction_cap``.
    """
    lw, tol, cap = p.lane_width, p.lane_centre_tol, p.lateral_prediction_cap
    right = vy > 0.0
    sgn = np.where(right, 1.0, -1.0)
    # next centre in the direction of motion: ceil((y - tol) / lw) or floor((y + tol) / lw)
    goal = -sgn * np.floor((tol - sgn * y) / lw) * lw
    # reachable displacement in the direction of motion (>= 0), capped
    room = np.minimum(np.maximum(sgn * (goal - y), 0.0), cap)
    room[vy == 0.0] = 0.0
    raw = np.abs(vy)[None, :] * t[:, None]
    # (a vehicle within 1 cm of where it is going counts as aligned with the road)
    drifting = (raw < room) & (room > 0.01)
    return y + sgn * np.minimum(raw, room), drifting


def body_direction(others: Surroundings) -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) of each other vehicle's body direction: its heading when known, else the
    direction of its velocity (the road's for a standing car)."""
    if others.heading is not None:
        return np.cos(others.heading), np.sin(others.heading)
    sp = np.sqrt(others.vx * others.vx + others.vy * others.vy)
    moving = sp > EPS
    co = np.where(moving, others.vx / np.where(moving, sp, 1.0), 1.0)
    so = np.where(moving, others.vy / np.where(moving, sp, 1.0), 0.0)
    return co, so


def predict_boxes(
    others: Surroundings, t: np.ndarray, p: LatticeParams, x_pred: np.ndarray | None = None
) -> Boxes:
    """Predict the other vehicles' boxes (constant accel, drift to the next lane centre).

    While a vehicle drifts sideways its box is that of its oriented body (its heading,
    or that of its velocity); once it is predicted on the centre line it is aligned with
    the road.  A standing one keeps its heading.
    """
    if x_pred is None:
        x_pred = predict_constant_accel(others.x, others.vx, others.ax, t)[0]
    v_end = np.maximum(others.vx + others.ax * t[-1], 0.0)  # constant accel, stops at 0
    oy, drifting = predict_lateral(others.y, others.vy, t, p)
    off = 0.5 * others.length - p.rear_overhang  # rear axle -> body centre
    if others.heading is not None:
        # a (nearly) standing car keeps its orientation: one stuck across a lane line
        still = others.vx * others.vx + others.vy * others.vy < p.still_speed**2
        oriented = drifting | (still & (np.abs(others.heading) > 1e-3))[None, :]
    else:
        oriented = drifting
    if not oriented.any():  # all aligned with the road
        return Boxes(x_pred + off, oy, 0.5 * others.length, 0.5 * others.width, v_end)
    co, so = body_direction(others)
    co_k = np.where(oriented, co[None, :], 1.0)
    so_k = np.where(oriented, so[None, :], 0.0)
    hx, hy = half_extents(others.length[None, :], others.width[None, :], co_k, so_k)
    return Boxes(x_pred + off * co_k, oy + off * so_k, hx, hy, v_end)


def near_pairs(
    boxes: Boxes, s: np.ndarray, d: np.ndarray, s_d: np.ndarray, p: LatticeParams
) -> tuple[np.ndarray, np.ndarray]:
    """(sample, vehicle) pairs (k, n), sorted by k, touching the envelope of the ego paths.

    The envelope (over all candidates (C, K)) is padded by a bound of the ego body
    around its rear axle for headings within ``max_heading`` (the checker rejects any
    candidate beyond) and the margins and, ahead, by the time-gap distance of the
    headway cost and, at the last sample, by the braking distance of the terminal check.
    """
    sn = math.sin(p.max_heading)
    off = abs(0.5 * p.ego_length - p.rear_overhang)  # rear axle -> body centre
    pad_x = off + 0.5 * p.ego_length + 0.5 * p.ego_width * sn + p.margin_lon
    pad_y = off * sn + 0.5 * p.ego_length * sn + 0.5 * p.ego_width + p.margin_lat
    v_hi = np.maximum(s_d.max(axis=0), 0.0)  # (K,)
    ahead = max(p.obstacle_gap, p.margin_lon) + p.obstacle_time_gap * v_hi
    ahead[-1] += v_hi[-1] ** 2 / (2.0 * p.max_decel)
    lo_x, hi_x = s.min(axis=0) - pad_x, s.max(axis=0) + pad_x + ahead  # (K,)
    lo_y, hi_y = d.min(axis=0) - pad_y, d.max(axis=0) + pad_y
    hit = (boxes.cx + boxes.hx > lo_x[:, None]) & (boxes.cx - boxes.hx < hi_x[:, None])
    hit &= (boxes.cy + boxes.hy > lo_y[:, None]) & (boxes.cy - boxes.hy < hi_y[:, None])
    flat = hit.ravel().nonzero()[0]  # row-major: sorted by k
    k, n = np.divmod(flat, hit.shape[1])
    return k, n

def near_pairs_stacked(
    cat: Boxes, owner: np.ndarray, s: np.ndarray, d: np.ndarray, s_d: np.ndarray,
    bounds: Sequence[int], groups: np.ndarray, n_g: int, p: LatticeParams,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`near_pairs` of several groups at once: the vehicles are the columns of
    ``cat`` (half extents (K, N)), ``owner`` (N,) their group; group ``groups[i]``'s paths
    are rows ``bounds[i]:bounds[i + 1]`` of ``s``, ``d``, ``s_d`` (each at least one row;
    groups not listed have none).  The envelopes by one segment reduction each (minima
    and maxima are exact), the hits in one comparison.  Returns the pairs (sample k,
    column) sorted by group, then by k, then by column -- :func:`near_pairs` of each
    group in turn (its vehicle n = column - the group's first) -- and the pairs of each
    of the ``n_g`` groups."""
    sn = math.sin(p.max_heading)
    off = abs(0.5 * p.ego_length - p.rear_overhang)  # rear axle -> body centre
    pad_x = off + 0.5 * p.ego_length + 0.5 * p.ego_width * sn + p.margin_lon
    pad_y = off * sn + 0.5 * p.ego_length * sn + 0.5 * p.ego_width + p.margin_lat
    starts = np.asarray(bounds[:-1])
    v_hi = np.maximum(np.maximum.reduceat(s_d, starts, axis=0), 0.0)  # (B, K)
    ahead = max(p.obstacle_gap, p.margin_lon) + p.obstacle_time_gap * v_hi
    ahead[:, -1] += v_hi[:, -1] ** 2 / (2.0 * p.max_decel)
    env = np.empty((4, n_g, s.shape[1]))
    env[0], env[1], env[2], env[3] = np.inf, -np.inf, np.inf, -np.inf  # no paths: no hit
    env[0, groups] = np.minimum.reduceat(s, starts, axis=0) - pad_x
    env[1, groups] = np.maximum.reduceat(s, starts, axis=0) + pad_x + ahead
    env[2, groups] = np.minimum.reduceat(d, starts, axis=0) - pad_y
    env[3, groups] = np.maximum.reduceat(d, starts, axis=0) + pad_y
    lo_x, hi_x, lo_y, hi_y = (e[owner].T for e in env)  # (K, N)
    hit = (cat.cx + cat.hx > lo_x) & (cat.cx - cat.hx < hi_x)
    hit &= (cat.cy + cat.hy > lo_y) & (cat.cy - cat.hy < hi_y)
    k, col = np.divmod(hit.ravel().nonzero()[0], hit.shape[1])  # row-major: sorted by k
    grp = owner[col]
    order = np.argsort(grp, kind="stable")
    return k[order], col[order], np.bincount(grp, minlength=n_g)


def half_extents(
    length: np.ndarray | float, width: np.ndarray | float, c: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Half extents (x, y) of the axis-aligned box around an oriented rectangle."""
    ac, as_ = np.abs(c), np.abs(s)
    return 0.5 * length * ac + 0.5 * width * as_, 0.5 * length * as_ + 0.5 * width * ac


def predict_boxes_stacked(
    others: Surroundings, t: np.ndarray, p: LatticeParams, x_pred: np.ndarray, bounds: list[int]
) -> tuple[list[Boxes], Boxes]:
    """:func:`predict_boxes` of each group of vehicles ``bounds[b]:bounds[b + 1]`` of
    ``others`` (one group per plan request), computed at once, and all groups' boxes side
    by side (half extents (K, N), those of an aligned group repeated over the samples).

    Elementwise per vehicle, so each group's boxes are bit for bit those of
    :func:`predict_boxes` on the group alone (which keeps a group in which nobody is
    oriented aligned, (N,) half extents; tests compare the two).
    """
    v_end = np.maximum(others.vx + others.ax * t[-1], 0.0)
    oy, drifting = predict_lateral(others.y, others.vy, t, p)
    off = 0.5 * others.length - p.rear_overhang
    if others.heading is not None:
        still = others.vx * others.vx + others.vy * others.vy < p.still_speed**2
        oriented = drifting | (still & (np.abs(others.heading) > 1e-3))[None, :]
    else:
        oriented = drifting
    groups = list(zip(bounds[:-1], bounds[1:]))
    turned = [bool(oriented[:, lo:hi].any()) for lo, hi in groups]
    shape = (t.size, others.x.size)
    if not all(turned):
        ax_x, ax_hx, ax_hy = x_pred + off, 0.5 * others.length, 0.5 * others.width
        cat = Boxes(ax_x, oy, np.broadcast_to(ax_hx, shape), np.broadcast_to(ax_hy, shape), v_end)
    if any(turned):
        co, so = body_direction(others)
        co_k = np.where(oriented, co[None, :], 1.0)
        so_k = np.where(oriented, so[None, :], 0.0)
        hx, hy = half_extents(others.length[None, :], others.width[None, :], co_k, so_k)
        cx, cy = x_pred + off * co_k, oy + off * so_k
        if all(turned):
            cat = Boxes(cx, cy, hx, hy, v_end)
        else:
            col = np.repeat(turned, [hi - lo for lo, hi in groups])[None, :]
            cat = Boxes(np.where(col, cx, ax_x), np.where(col, cy, oy), np.where(col, hx, ax_hx),
                        np.where(col, hy, ax_hy), v_end)  # fmt: skip
    return [
        Boxes(cx[:, lo:hi], cy[:, lo:hi], hx[:, lo:hi], hy[:, lo:hi], v_end[lo:hi]) if tr
        else Boxes(ax_x[:, lo:hi], oy[:, lo:hi], ax_hx[lo:hi], ax_hy[lo:hi], v_end[lo:hi])
        for (lo, hi), tr in zip(groups, turned)
    ], cat  # fmt: skip
