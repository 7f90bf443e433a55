"""Geometry of the straight highway and its optional on-ramp."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from grdf.sim.config import RoadConfig


def lane_index(y: npt.ArrayLike, lane_width: float) -> np.ndarray:
    """Index of the lane whose centre line (k * lane_width) is nearest to each y.

    The one lane-of-y rule of grdf: exactly on a lane line, y = (k + 1/2) lane_width, the
    lower index k wins (lane 0 is the leftmost, so the tie goes left).  No clipping to
    the road: a y beyond the edges gives an index outside it.
    """
    return np.ceil(np.asarray(y, dtype=float) / lane_width - 0.5).astype(np.int64)


class Road:
    """Lane centres and extents; lane ``lanes_count`` is the ramp when there is one."""

    def __init__(self, config: RoadConfig) -> None:
        self.config = config
        self.lanes_count = config.lanes_count
        self.lane_width = config.lane_width
        n = config.lanes_count + (1 if config.ramp else 0)
        self.n_lanes = n
        self.lane_y = np.arange(n, dtype=float) * config.lane_width
        self.lane_x_min = np.full(n, -np.inf)
        self.lane_x_max = np.full(n, np.inf)
        if config.ramp:
            self.lane_x_min[-1] = config.ramp_start
            self.lane_x_max[-1] = config.merge_end

    @property
    def has_ramp(self) -> bool:
        """Whether the road has an on-ramp lane."""
        return self.config.ramp

    def lane_centre(self, lane: np.ndarray) -> np.ndarray:
        """y of the centre line of each lane index [m]."""
        return np.asarray(lane, dtype=float) * self.lane_width

    def closest_lane(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Index of the lane whose centre is nearest (:func:`lane_index`), among lanes
        that exist at x.

        The simulator passes body centres (highway-env judges lanes there).  The ramp
        lane exists only on [ramp_start, merge_end]; elsewhere its side of the road
        belongs to the rightmost main lane.
        """
        lane = lane_index(y, self.lane_width)
        top = self.lanes_count - 1
        if self.has_ramp:
            on_ramp_x = (x >= self.config.ramp_start) & (x <= self.config.merge_end)
            top_arr = np.where(on_ramp_x, self.lanes_count, top)
            return np.minimum(np.maximum(lane, 0), top_arr)
        return np.minimum(np.maximum(lane, 0), top)

    def on_ramp(self, x: np.ndarray) -> np.ndarray:
        """Whether the ramp lane exists at x (always False without a ramp)."""
        if not self.config.ramp:
            return np.zeros(np.shape(x), dtype=bool)
        return (x >= self.config.ramp_start) & (x <= self.config.merge_end)

    def in_merge_zone(self, x: np.ndarray) -> np.ndarray:
        """Whether x lies inside the merge zone (always False without a ramp)."""
        if not self.config.ramp:
            return np.zeros(np.shape(x), dtype=bool)
        return (x >= self.config.merge_start) & (x <= self.config.merge_end)

    def on_road(self, y: np.ndarray, width: np.ndarray) -> np.ndarray:
        """Whether a body of the given width stays within the main carriageway laterally."""
        lo = -0.5 * self.lane_width + 0.5 * width
        hi = (self.lanes_count - 0.5) * self.lane_width - 0.5 * width
        return (y >= lo) & (y <= hi)
