"""Physical sub-platoon (coalition) detection, Eq. 20.

Consecutive platoon members i and i+1 (in platoon order, vehicle 0 at the front) belong to the
same physical sub-platoon iff

* they are in the same lane,
* |x_i - x_{i+1}| < x_lim (30 m) and |y_i - y_{i+1}| < y_lim (1.5 m)  (Eq. 20), and
* no other vehicle is in that lane strictly between them longitudinally ("no other vehicle is
  between them", Section V).  "Other" means background vehicles/obstacles and also any platoon
  member other than i and i+1 (e.g. a member that overtook), since it physically splits the pair.

Lanes: if lane arrays are not given they are derived from y by ``grdf.sim.road.lane_index``
(nearest lane centre; exactly on a lane line, the lower index).  Positions are reference points
(rear axles).  The result is a contiguous partition in the format of
:mod:`grdf.game.configurations`, directly comparable with the upper layer's action.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grdf.errors import ConfigError, check_finite, check_range, number_array
from grdf.game.configurations import MAX_PLATOON_SIZE, Partition, configuration_from_index
from grdf.sim.road import lane_index

__all__ = [
    "X_LIM",
    "Y_LIM",
    "detect_subplatoons",
    "lane_of",
    "partition_of_links",
    "same_subplatoon_links",
    "subplatoon_count_frames",
    "subplatoons_of",
]

X_LIM = 30.0  # [m] Eq. 20 longitudinal limit between consecutive members
Y_LIM = 1.5  # [m] Eq. 20 lateral limit between consecutive members


def lane_of(y: ArrayLike, lane_width: float = 4.0) -> NDArray[np.int64]:
    """Lane index of lateral positions: nearest lane centre (grdf.sim.road.lane_index);
    a NaN or infinite y has no lane (``ConfigError``)."""
    check_range("lane_width", lane_width, 0.0, None, low_open=True)
    ys = number_array("y", y)
    check_finite(("y", ys), allowed="finite lateral positions [m]")
    return lane_index(ys, lane_width)


def _vec(name: str, value: ArrayLike | None, n: int | None = None) -> NDArray[np.float64]:
    """1-D float array (empty for None) with optional length check."""
    arr = np.zeros(0) if value is None else number_array(name, value).reshape(-1)
    if n is not None and arr.shape[0] != n:
        raise ConfigError(name, arr.shape, f"length {n}")
    return arr


def _lanes(name: str, value: ArrayLike, n: int) -> NDArray[np.int64]:
    """1-D array of ``n`` lane indices: integers, or floats with integral values."""
    arr = np.asarray(value).reshape(-1)
    if arr.shape[0] != n:
        raise ConfigError(name, arr.shape, f"length {n}")
    whole = arr.dtype.kind in "iu" or (
        arr.dtype.kind == "f" and bool(np.isfinite(arr).all() and (arr == np.floor(arr)).all()))
    if not whole:
        raise ConfigError(name, value, "integer lane indices")
    return arr


def same_subplatoon_links(
    platoon_x: ArrayLike,
    platoon_y: ArrayLike,
    platoon_lane: ArrayLike | None = None,
    other_x: ArrayLike | None = None,
    other_y: ArrayLike | None = None,
    other_lane: ArrayLike | None = None,
    x_lim: float = X_LIM,
    y_lim: float = Y_LIM,
    lane_width: float = 4.0,
) -> NDArray[np.bool_]:
    """(n-1,) bool: True at k iff members k and k+1 are in the same physical sub-platoon (Eq. 20)."""
    check_range("x_lim", x_lim, 0.0, None, low_open=True)
    check_range("y_lim", y_lim, 0.0, None, low_open=True)
    check_range("lane_width", lane_width, 0.0, None, low_open=True)  # (lane_of's check, once)
    px = _vec("platoon_x", platoon_x)
    n = px.shape[0]
    if not 1 <= n <= MAX_PLATOON_SIZE:
        raise ConfigError("platoon_x", n, f"1..{MAX_PLATOON_SIZE} platoon vehicles")
    py = _vec("platoon_y", platoon_y, n)
    ox = _vec("other_x", other_x)
    oy = _vec("other_y", other_y, ox.shape[0])
    x, y = px.tolist(), py.tolist()
    bx = ox.tolist() + x  # the blockers' x: background vehicles, then the members
    if other_lane is None:
        ol = _lane_values(oy, lane_width)  # NaN or inf in oy: a non-finite lane value
        o_sum = sum(ol)
    else:
        ol, o_sum = _lanes("other_lane", other_lane, ox.shape[0]).tolist(), sum(oy.tolist())
    # a sum is finite iff every term is (or it overflowed: then the exact check decides)
    if not math.isfinite(sum(bx) + sum(y) + o_sum):
        check_finite(("platoon_x", px), ("platoon_y", py), ("other_x", ox), ("other_y", oy),
                     allowed="finite positions")
    pl = lane_index(py, lane_width) if platoon_lane is None else _lanes("platoon_lane",
                                                                        platoon_lane, n)
    return _eq20_lists(x, y, pl.tolist(), bx, ol, x_lim, y_lim)


def _lane_values(y: NDArray[np.float64], lane_width: float) -> list[float]:
    """:func:`grdf.sim.road.lane_index` of ``y`` as a list of (integral) floats, without the
    cast to int: equal lanes compare equal as before, and a non-finite y stays non-finite."""
    return np.ceil(y / lane_width - 0.5).tolist()  # type: ignore[no-any-return]


def _eq20_links(px: NDArray[np.float64], py: NDArray[np.float64], pl: NDArray[np.int64],
                ox: NDArray[np.float64], ol: NDArray[np.int64], x_lim: float, y_lim: float
                ) -> NDArray[np.bool_]:
    """Eq. 20 on consecutive pairs (k, k+1) of validated arrays (see same_subplatoon_links)."""
    x = px.tolist()
    return _eq20_lists(x, py.tolist(), np.asarray(pl).tolist(), ox.tolist() + x,
                       np.asarray(ol).tolist(), x_lim, y_lim)  # fmt: skip


def _eq20_lists(x: list[float], y: list[float], lane: list[int], bx: list[float],
                ol: list[int] | list[float], x_lim: float, y_lim: float) -> NDArray[np.bool_]:
    """Eq. 20 on consecutive pairs (k, k+1) in Python scalars (n <= 8 pairs, a few tens of
    blockers; the same comparisons as on arrays): members' x, y, lanes; the blockers' x
    (the M others', then the members' ``x``) and the others' lanes ``ol``."""
    # blockers: background vehicles, plus platoon members other than the pair itself
    bl = ol + lane
    m = len(ol)
    links = []
    for k in range(len(x) - 1):
        ok = lane[k] == lane[k + 1] and abs(x[k] - x[k + 1]) < x_lim and abs(y[k] - y[k + 1]) < y_lim
        if ok:  # (a loop that stops at the first blocker: any() of a generator, without it)
            lo, hi, lk = min(x[k], x[k + 1]), max(x[k], x[k + 1]), lane[k]
            for j, (b_x, b_lane) in enumerate(zip(bx, bl, strict=True)):
                if b_lane == lk and lo < b_x < hi and j - m not in (k, k + 1):
                    ok = False
                    break
        links.append(ok)
    return np.array(links, dtype=bool)


def partition_of_links(links: NDArray[np.bool_]) -> Partition:
    """The contiguous partition whose groups are joined by ``links`` (n-1,): a new group
    starts after every broken link (the configuration index has bit k set for a cut after k)."""
    ok = np.asarray(links, dtype=bool).tolist()
    return configuration_from_index(len(ok) + 1, sum(1 << k for k, j in enumerate(ok) if not j))


def subplatoons_of(px: NDArray[np.float64], py: NDArray[np.float64], ox: NDArray[np.float64],
                   oy: NDArray[np.float64], lane_width: float) -> Partition:
    """:func:`detect_subplatoons` with the default limits on float arrays the caller has
    checked (the decision layers' view): no validation, lanes from y."""
    links = _eq20_links(px, py, lane_index(py, lane_width), ox, lane_index(oy, lane_width),
                        X_LIM, Y_LIM)  # fmt: skip
    return partition_of_links(links)


def detect_subplatoons(
    platoon_x: ArrayLike,
    platoon_y: ArrayLike,
    platoon_lane: ArrayLike | None = None,
    other_x: ArrayLike | None = None,
    other_y: ArrayLike | None = None,
    other_lane: ArrayLike | None = None,
    x_lim: float = X_LIM,
    y_lim: float = Y_LIM,
    lane_width: float = 4.0,
) -> Partition:
    """Physical sub-platoons (Eq. 20) as a contiguous partition, e.g. ``((0,), (1, 2))``.

    ``platoon_*`` (n,) in platoon order; ``other_*`` (M,) background vehicles and obstacles
    (None = none).  Lane arrays default to lanes derived from y with ``lane_width``.
    """
    links = same_subplatoon_links(
        platoon_x, platoon_y, platoon_lane, other_x, other_y, other_lane, x_lim, y_lim, lane_width
    )
    return partition_of_links(links)


def _blocked(lo: NDArray[np.float64], hi: NDArray[np.float64], lane: NDArray[np.int64],
             bx: NDArray[np.float64], bl: NDArray[np.int64], mask: NDArray[np.bool_]
             ) -> NDArray[np.bool_]:  # fmt: skip
    """(T, n-1): some blocker j with ``mask[t, k, j]`` is in pair k's lane strictly between
    the pair's x (``lo``, ``hi``, ``lane``: (T, n-1); blockers ``bx``, ``bl``: (T, M))."""
    inside = (lo[..., None] < bx[:, None, :]) & (bx[:, None, :] < hi[..., None])
    return np.any(mask & inside & (bl[:, None, :] == lane[..., None]), axis=2)


def _frame_array(name: str, value: ArrayLike, dtype: type) -> NDArray[Any]:
    """``value`` as a 2-D array of ``dtype`` (T frames, one column per vehicle), or ConfigError."""
    arr = number_array(name, value, dtype=dtype)
    if arr.ndim != 2:
        raise ConfigError(name, arr.shape, "a 2-D array (frames, vehicles)")
    return arr


def _frames(px: ArrayLike, py: ArrayLike, ox: ArrayLike, oy: ArrayLike, others: ArrayLike
            ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                       NDArray[np.float64], NDArray[np.bool_]]:  # fmt: skip
    """The arguments of :func:`subplatoon_count_frames` as arrays of matching shapes:
    (T, n) members (1 <= n <= MAX_PLATOON_SIZE) and (T, M) other slots, or ConfigError."""
    x, y = _frame_array("px", px, np.float64), _frame_array("py", py, np.float64)
    if not 1 <= x.shape[1] <= MAX_PLATOON_SIZE:
        raise ConfigError("px", x.shape, f"(T, n) with 1..{MAX_PLATOON_SIZE} platoon vehicles")
    if y.shape != x.shape:
        raise ConfigError("py", y.shape, f"the shape of px {x.shape}")
    on = _frame_array("others", others, bool)
    if on.shape[0] != x.shape[0]:
        raise ConfigError("others", on.shape, f"(T, M) with T = {x.shape[0]} frames, as px")
    bx, by = _frame_array("ox", ox, np.float64), _frame_array("oy", oy, np.float64)
    for name, arr in (("ox", bx), ("oy", by)):
        if arr.shape != on.shape:
            raise ConfigError(name, arr.shape, f"the shape of others {on.shape}")
    return x, y, bx, by, on


def subplatoon_count_frames(px: ArrayLike, py: ArrayLike, ox: ArrayLike, oy: ArrayLike,
                            others: ArrayLike, lane_width: float = 4.0) -> NDArray[np.int64]:
    """Number of physical sub-platoons (Eq. 20) in each of T frames at once: frame t is
    ``len(detect_subplatoons(px[t], py[t], None, ox[t, m], oy[t, m]))`` with
    ``m = others[t]``, the same comparisons.

    ``px``, ``py`` (T, n) the members in platoon order; ``ox``, ``oy`` (T, M) every other
    slot, ``others`` (T, M) bool: which of them are on the road (the background vehicles
    and obstacles of that frame).
    """
    check_range("lane_width", lane_width, 0.0, None, low_open=True)
    x, y, ox_, oy_, on = _frames(px, py, ox, oy, others)
    bx = np.where(on, ox_, 0.0)
    bl = lane_index(np.where(on, oy_, 0.0), lane_width)
    lane = lane_index(y, lane_width)
    same = (lane[:, :-1] == lane[:, 1:]) & (np.abs(x[:, :-1] - x[:, 1:]) < X_LIM) & (
        np.abs(y[:, :-1] - y[:, 1:]) < Y_LIM)
    lo, hi, k_lane = np.minimum(x[:, :-1], x[:, 1:]), np.maximum(x[:, :-1], x[:, 1:]), lane[:, :-1]
    n = x.shape[1]
    pair = np.arange(n - 1)[:, None]
    not_pair = (np.arange(n)[None, :] != pair) & (np.arange(n)[None, :] != pair + 1)  # (n-1, n)
    blocked = _blocked(lo, hi, k_lane, bx, bl, on[:, None, :]) | _blocked(
        lo, hi, k_lane, x, lane, not_pair[None])
    return 1 + np.sum(~(same & ~blocked), axis=1)
