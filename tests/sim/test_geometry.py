"""Neighbour queries and collision broad phase equal their brute-force definitions."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.sim.collision import find_collisions, rectangle_corners, sat_overlap
from grdf.sim.neighbours import NONE, lane_occupancy, neighbours_in_lane


def brute_neighbours(x, y, lane_y, width, lane, i):
    on = np.abs(y - lane_y[lane]) <= 0.5 * width + 1.0
    on[i] = False
    front = [j for j in np.flatnonzero(on) if x[j] >= x[i]]
    rear = [j for j in np.flatnonzero(on) if x[j] < x[i]]
    f = min(front, key=lambda j: x[j]) if front else NONE
    r = max(rear, key=lambda j: x[j]) if rear else NONE
    return f, r


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 40), st.integers(0, 10_000))
def test_neighbours_match_brute_force(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 300, n)
    y = rng.choice([0.0, 4.0, 8.0], n) + rng.uniform(-2.0, 2.0, n)
    lane_y = np.array([0.0, 4.0, 8.0])
    occ = lane_occupancy(x, y, np.ones(n, bool), lane_y, 4.0, np.full(3, -np.inf), np.full(3, np.inf))
    for lane in range(3):
        q = np.arange(n)
        f, r = neighbours_in_lane(occ, np.full(n, lane), q, x)
        for i in range(n):
            assert (f[i], r[i]) == brute_neighbours(x, y, lane_y, 4.0, lane, i)


def test_sat_known_cases() -> None:
    c = rectangle_corners(np.array([0.0, 4.9, 5.1, 0.0]), np.array([0.0, 0.0, 0.0, 2.5]),
                          np.zeros(4), np.full(4, 5.0), np.full(4, 2.0))
    h = np.zeros(1)
    assert sat_overlap(c[[0]], c[[1]], h, h)[0]  # 4.9 m apart, 5 m long: overlap
    assert not sat_overlap(c[[0]], c[[2]], h, h)[0]  # 5.1 m apart: clear
    assert not sat_overlap(c[[0]], c[[3]], h, h)[0]  # side by side 2.5 m apart, 2 m wide
    # A car rotated by 90 degrees touching the end of another.
    c2 = rectangle_corners(np.array([0.0, 3.4]), np.array([0.0, 0.0]), np.array([0.0, np.pi / 2]),
                           np.full(2, 5.0), np.full(2, 2.0))
    assert sat_overlap(c2[[0]], c2[[1]], np.zeros(1), np.array([np.pi / 2]))[0]
    # Rotated 45 degrees: corner-to-corner clear although the axis-aligned boxes overlap.
    c3 = rectangle_corners(np.array([0.0, 4.6]), np.array([0.0, 3.0]), np.array([0.0, np.pi / 4]),
                           np.full(2, 5.0), np.full(2, 2.0))
    assert not sat_overlap(c3[[0]], c3[[1]], np.zeros(1), np.array([np.pi / 4]))[0]


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 60), st.integers(0, 10_000))
def test_broad_phase_finds_every_overlap(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 60, n)
    y = rng.uniform(-1, 9, n)
    h = rng.uniform(-0.6, 0.6, n)
    L, W, ro = np.full(n, 5.0), np.full(n, 2.0), np.full(n, 1.0)
    i, j = find_collisions(x, y, h, L, W, ro)
    got = {tuple(sorted(p)) for p in zip(i.tolist(), j.tolist())}
    cx, cy = x + 1.5 * np.cos(h), y + 1.5 * np.sin(h)
    corners = rectangle_corners(cx, cy, h, L, W)
    ii, jj = np.triu_indices(n, 1)
    hit = sat_overlap(corners[ii], corners[jj], h[ii], h[jj])
    want = {(int(a), int(b)) for a, b in zip(ii[hit], jj[hit])}
    assert got == want
