"""Vehicle state as arrays over vehicle slots (struct of arrays)."""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields

import numpy as np

from grdf.sim.config import DriverStyle
from grdf.sim.idm import IDMParams

HDV = 0
CAV = 1
# Harmless values for unused slots, so whole-array updates never divide by zero.
EMPTY_SLOT_DEFAULTS = {
    "length": 5.0, "width": 2.0, "wheelbase": 3.0, "rear_overhang": 1.0,
    "comfort_acc_max": 3.0, "comfort_acc_min": -5.0, "jam_distance": 5.0, "gap_offset": 5.0,
    "time_headway": 1.5, "delta": 4.0, "lane_change_delay": 1.0, "crashed_at": np.inf,
}


_BOOL_FIELDS = ("active", "crashed", "ramp")
_INT_FIELDS = ("kind", "vid", "lane", "target_lane", "style")


def _dtype(name: str) -> type:
    """Array dtype of a VehicleArrays field."""
    return bool if name in _BOOL_FIELDS else np.int64 if name in _INT_FIELDS else np.float64


@dataclass
class VehicleArrays:
    """All vehicles of the simulation; slot ``i`` is in use when ``active[i]``."""

    active: np.ndarray
    kind: np.ndarray  # HDV or CAV
    vid: np.ndarray  # unique id of the vehicle occupying the slot
    x: np.ndarray  # [m] rear-axle centre
    y: np.ndarray  # [m]
    heading: np.ndarray  # [rad]
    # [m] body centre, derived from x, y, heading: the simulator refreshes it after every
    # move and placement (call refresh_centres after writing positions by hand)
    xc: np.ndarray
    yc: np.ndarray
    speed: np.ndarray  # [m/s]
    accel: np.ndarray  # [m/s^2] applied this step
    steering: np.ndarray  # [rad] applied this step
    length: np.ndarray  # [m]
    width: np.ndarray  # [m]
    rear_overhang: np.ndarray  # [m]
    wheelbase: np.ndarray  # [m]
    lane: np.ndarray  # closest lane
    target_lane: np.ndarray  # lane steered to
    crashed: np.ndarray
    crashed_at: np.ndarray  # [s] episode time of the first crash (inf: never crashed)
    ramp: np.ndarray  # vehicle entered from the ramp and has not merged yet
    timer: np.ndarray  # [s] MOBIL decision timer
    style: np.ndarray  # index into TrafficConfig.styles (-1 for CAVs)
    target_speed: np.ndarray  # [m/s] IDM v0
    comfort_acc_max: np.ndarray  # [m/s^2]
    comfort_acc_min: np.ndarray  # [m/s^2]
    jam_distance: np.ndarray  # [m]
    gap_offset: np.ndarray  # [m] IDM gap offset (grdf.sim.idm)
    time_headway: np.ndarray  # [s]
    delta: np.ndarray  # [-]
    politeness: np.ndarray  # [-]
    min_acc_gain: np.ndarray  # [m/s^2]
    max_braking_imposed: np.ndarray  # [m/s^2]
    lane_change_delay: np.ndarray  # [s]
    forced_decel: np.ndarray  # [m/s^2] forced lane changes (0 = never)
    forced_gap: np.ndarray  # [m]
    forced_below: np.ndarray  # [-]
    forced_patience: np.ndarray  # [s]
    held: np.ndarray  # [s] time spent below forced_below x the desired speed
    brake_decel: np.ndarray  # [m/s^2] > 0 while a scripted hard brake is active, < 0 armed
    brake_speed: np.ndarray  # [m/s] speed the hard brake ends at

    @classmethod
    def empty(cls, capacity: int) -> VehicleArrays:
        """``capacity`` inactive slots."""
        kw: dict[str, np.ndarray] = {f.name: np.empty(capacity, dtype=_dtype(f.name))
                                     for f in fields(cls)}
        v = cls(**kw)
        v.clear()
        return v

    def clear(self) -> None:
        """Make every slot empty again, in place (views into a batch stay views)."""
        for f in fields(self):
            getattr(self, f.name)[:] = EMPTY_SLOT_DEFAULTS.get(f.name, 0)

    def refresh_centres(self, idx: np.ndarray | slice = slice(None)) -> None:
        """Recompute the body centres ``xc``, ``yc`` of the given slots."""
        off = 0.5 * self.length[idx] - self.rear_overhang[idx]
        self.xc[idx] = self.x[idx] + off * np.cos(self.heading[idx])
        self.yc[idx] = self.y[idx] + off * np.sin(self.heading[idx])

    def block(self, start: int, stop: int) -> VehicleArrays:
        """Slots ``start:stop`` as views: writing to the block writes to these arrays."""
        return VehicleArrays(**{f.name: getattr(self, f.name)[start:stop] for f in fields(self)})

    @property
    def capacity(self) -> int:
        """Number of slots."""
        return int(self.active.shape[0])

    def idm(self, idx: np.ndarray | slice = slice(None)) -> IDMParams:
        """IDM parameters of the given slots."""
        return IDMParams(
            self.comfort_acc_max[idx], self.comfort_acc_min[idx], self.jam_distance[idx],
            self.time_headway[idx], self.delta[idx], self.gap_offset[idx],
        )

    def free_slots(self, n: int) -> np.ndarray:
        """Up to ``n`` inactive slot indices (lowest first)."""
        return np.flatnonzero(~self.active)[:n]

    def copy(self) -> VehicleArrays:
        """Deep copy."""
        return VehicleArrays(**{f.name: getattr(self, f.name).copy() for f in fields(self)})


def draw_drivers(
    rng: np.random.Generator,
    n: int,
    styles: tuple[DriverStyle, ...],
    weights: np.ndarray,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Draw ``n`` drivers: a style index each and its per-vehicle IDM/MOBIL parameters.

    Within a style, a, |b|, s0 and T are scaled by ``1 + spread * z`` with z ~ N(0, 1)
    clipped to [-2, 2] and delta is uniform in the style's ``delta_range`` (highway-env's
    ``randomize_behavior``).  The draw order is fixed, so a seed fixes the result.
    """
    w = np.asarray(weights, dtype=float)
    style = rng.choice(len(styles), size=n, p=w / w.sum())
    z = np.clip(rng.standard_normal((4, n)), -2.0, 2.0)
    u = rng.random(n)
    table = style_table(styles)
    out: dict[str, np.ndarray] = {}
    scale = np.clip(1.0 + table["spread"][style] * z, 0.5, 1.5)
    out["comfort_acc_max"] = table["comfort_acc_max"][style] * scale[0]
    out["comfort_acc_min"] = table["comfort_acc_min"][style] * scale[1]
    out["jam_distance"] = table["jam_distance"][style] * scale[2]
    out["time_headway"] = table["time_headway"][style] * scale[3]
    lo, hi = table["delta_lo"][style], table["delta_hi"][style]
    out["delta"] = lo + (hi - lo) * u
    for attr in _COPIED:
        out[attr] = table[attr][style]
    return style.astype(np.int64), out


_COPIED = ("gap_offset", "politeness", "min_acc_gain", "max_braking_imposed", "lane_change_delay",
           "forced_decel", "forced_gap", "forced_below", "forced_patience", "desired_speed_factor")


@functools.lru_cache(maxsize=32)
def style_table(styles: tuple[DriverStyle, ...]) -> dict[str, np.ndarray]:
    """Each style parameter as an array over the styles (styles are frozen, so cached)."""
    names = ("spread", "comfort_acc_max", "comfort_acc_min", "jam_distance", "time_headway",
             *_COPIED)
    table = {a: np.array([float(getattr(s, a)) for s in styles]) for a in names}
    table["delta_lo"] = np.array([float(s.delta_range[0]) for s in styles])
    table["delta_hi"] = np.array([float(s.delta_range[1]) for s in styles])
    for arr in table.values():
        arr.flags.writeable = False
    return table
