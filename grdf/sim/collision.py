"""Collisions between oriented body rectangles: sort-and-sweep broad phase + SAT.

The broad phase sorts bodies by the x of their centre and only pairs bodies whose
axis-aligned bounding boxes overlap, so the cost
stays near-linear in the number of vehicles; the narrow phase is the separating-
axis test on the (at most four) edge normals of the two rectangles.
"""

from __future__ import annotations

import numpy as np


def body_centres(
    x: np.ndarray, y: np.ndarray, heading: np.ndarray, length: np.ndarray, rear_overhang: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Centre of each body from its rear-axle reference point [m]."""
    off = 0.5 * length - rear_overhang
    return x + off * np.cos(heading), y + off * np.sin(heading)


def rectangle_corners(
    cx: np.ndarray, cy: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray
) -> np.ndarray:
    """Corners of oriented rectangles, shape (N, 4, 2)."""
    c, s = np.cos(heading), np.sin(heading)
    hl, hw = 0.5 * length, 0.5 * width
    sx = np.array([1.0, 1.0, -1.0, -1.0])
    sy = np.array([1.0, -1.0, -1.0, 1.0])
    lx = sx[None, :] * hl[:, None]
    ly = sy[None, :] * hw[:, None]
    px = cx[:, None] + lx * c[:, None] - ly * s[:, None]
    py = cy[:, None] + lx * s[:, None] + ly * c[:, None]
    return np.stack([px, py], axis=-1)


def sat_overlap(corners_a: np.ndarray, corners_b: np.ndarray, heading_a: np.ndarray,
                heading_b: np.ndarray) -> np.ndarray:
    """Separating-axis test for pairs of rectangles, (P, 4, 2) each -> (P,) bool."""
    axes = np.stack(
        [
            np.stack([np.cos(heading_a), np.sin(heading_a)], -1),
            np.stack([-np.sin(heading_a), np.cos(heading_a)], -1),
            np.stack([np.cos(heading_b), np.sin(heading_b)], -1),
            np.stack([-np.sin(heading_b), np.cos(heading_b)], -1),
        ],
        axis=1,
    )  # (P, 4 axes, 2)
    pa = np.einsum("pcd,pad->pac", corners_a, axes)  # (P, axes, corners)
    pb = np.einsum("pcd,pad->pac", corners_b, axes)
    separated = (pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))
    return ~separated.any(-1)


def candidate_pairs(
    cx: np.ndarray,
    cy: np.ndarray,
    rx: np.ndarray,
    ry: np.ndarray,
    group: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Broad phase: pairs (i, j) whose axis-aligned bounding boxes (half extents rx, ry
    around the centres) overlap.

    Sort by x, then compare each body with its k-th successor for k = 1, 2, ... while any
    successor is still within reach: the number of sweeps is the largest number of bodies
    overlapping one x interval, not the number of bodies.  With ``group`` (the road of
    each body, for a batch of episodes) bodies sort by (group, x) and only bodies of one
    group pair up; each group's pairs come out in the order one road alone gives.
    """
    from grdf import jit

    n = cx.shape[0]
    empty = np.zeros(0, dtype=np.int64)
    if n < 2:
        return empty, empty
    order = np.argsort(cx, kind="stable") if group is None else np.lexsort((cx, group))
    xs, ys, rxs, rys = cx[order], cy[order], rx[order], ry[order]
    gs = None if group is None else group[order]
    if jit.JIT:  # one compiled loop (grdf.sim.collision_kernel), the same pairs in order
        from grdf.sim.collision_kernel import sweep_loop

        f = [np.asarray(a, dtype=np.float64) for a in (xs, ys, rxs, rys)]
        return sweep_loop(order.astype(np.int64, copy=False), (f[0], f[1], f[2], f[3]),
                          np.zeros(0, np.int64) if gs is None else gs.astype(np.int64))
    max_reach = 2.0 * float(rxs.max())
    ii, jj = [], []
    for k in range(1, n):
        dx = xs[k:] - xs[:-k]
        near = dx < max_reach
        if gs is not None:
            near &= gs[k:] == gs[:-k]
        if not np.any(near):
            break
        close = (dx < rxs[k:] + rxs[:-k]) & (np.abs(ys[k:] - ys[:-k]) < rys[k:] + rys[:-k])
        if gs is not None:
            close &= near
        sel = np.flatnonzero(close)
        if sel.size:
            ii.append(order[sel])
            jj.append(order[sel + k])
    if not ii:
        return empty, empty
    return np.concatenate(ii), np.concatenate(jj)


def find_collisions(
    x: np.ndarray,
    y: np.ndarray,
    heading: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    rear_overhang: np.ndarray,
    group: np.ndarray | None = None,
    settled: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """All pairs (i, j), i != j, of overlapping bodies among the given vehicles (of the
    same ``group`` when groups are given), leaving out pairs of two ``settled`` bodies
    (e.g. two cars that have both crashed already)."""
    cx, cy = body_centres(x, y, heading, length, rear_overhang)
    c, s = np.abs(np.cos(heading)), np.abs(np.sin(heading))
    rx = 0.5 * (length * c + width * s) + 1e-9
    ry = 0.5 * (length * s + width * c) + 1e-9
    i, j = candidate_pairs(cx, cy, rx, ry, group)
    if settled is not None and i.size:
        keep = ~(settled[i] & settled[j])
        i, j = i[keep], j[keep]
    if i.size == 0:
        return i, j
    ci = rectangle_corners(cx[i], cy[i], heading[i], length[i], width[i])
    cj = rectangle_corners(cx[j], cy[j], heading[j], length[j], width[j])
    hit = sat_overlap(ci, cj, heading[i], heading[j])
    return i[hit], j[hit]
