"""Profits of every CAV in every feasible joint action (Section V, Eq. 22-26), on arrays.

With the predicted paths of :mod:`grdf.game.prediction` (steps t_1..t_K; t_0 is the same for
every action and is left out):

* J_s (Eq. 23, safety) = -w_ris P_ris + k_tau min(TTC, ttc_cap) / ttc_cap
  + k_d min(gap / d_safe, 1), each averaged over the steps.  P_ris is the normalised risk
  field (Eq. 12, :mod:`grdf.risk.field`) at the CAV's body centre from every other vehicle
  and member, the TTC and the bumper gap are to the nearest vehicle ahead that overlaps the
  CAV's body laterally; d_safe is the platoon's bumper gap (d_target - length) behind a
  member (CACC makes it safe) and the planner's following distance (jam + time gap x v)
  behind anyone else.  The paper writes P_ris with a plus sign and the squared distance;
  SPEC asks for signs that reward safety, so risk enters negatively and both the TTC and the
  distance terms are capped and normalised to [0, 1] (read: docs/reading.md).
* J_e (Eq. 24, efficiency) = mean predicted longitudinal speed / ``speed_scale``.
* J_it (Eq. 25, integrity) = -H(S), the traffic entropy -sum_j (p_j / n_S) ln(p_j / n_S)
  of the coalition's members over their target lanes, so the coalition's sum is -n_S H(S)
  (SPEC: integrity is rewarded; the paper's p_j also counts background vehicles, which makes
  no sense for the coalition's integrity).
* Formation term (merging and holding phases only, J_mg of Eq. 22):
  - ``tracking`` (GRDF, Eq. 26): J_tr of CAV i = -(|x_p - x_i - d_target| / spacing_scale
    + k_y |y_p - y_i| / lateral_scale + k_v |v_p - v_i| / speed_error_scale) to its
    predecessor p in the coalition, at the end of the horizon (0 for a coalition leader), so
    the coalition's sum is J_tr(S) and a perfect formation scores 0;
  - ``pdi`` (GRDF-GT): -PDI(S) of the coalition's predicted end layout (grdf.pdi, Dijkstra;
    the other vehicles and the members outside S are obstacles), shared equally by its
    members, so the coalition's sum is -PDI(S).
* J_lc: a new lane change (a target lane other than the communicated one) costs ``w_lc``,
  aborting one under way ``w_abort``.  The paper has no such term; without it a difference
  of 1e-3 in the risk field starts a lane change (MOBIL's threshold a_thr stops that), and
  a game re-solved every 0.2 s on fresh predictions turns lane changes back and forth.

J = w_s J_s + w_e J_e + w_it J_it + (w_er J_tr or w_pdi (-PDI)) - J_lc.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from grdf import libm
from grdf.errors import ConfigError, check_range
from grdf.game.prediction import JointPrediction, OthersPrediction
from grdf.game.view import GameView
from grdf.pdi.batch import pdi_rows
from grdf.pdi.graph import PDIParams
from grdf.risk.field import RiskFieldParams, field_normaliser, kinetic_field

__all__ = [
    "FORMATIONS",
    "ProfitParams",
    "ProfitTable",
    "efficiency",
    "integrity",
    "pdi_formation",
    "profit_table",
    "safety",
    "safety_numpy",
    "tracking",
]

FloatArray = NDArray[np.float64]
FORMATIONS = ("tracking", "pdi", "none")
_SELF = 1.0e6  # [m] where a CAV's own column of the risk field is moved (its field vanishes)


@dataclass(frozen=True)
class ProfitParams:
    """Weights and scales of the profits (every term of J is normalised to about [-1, 1])."""

    w_s: float = 1.0  # [-] safety J_s: each of its three parts spans [0, 1]
    w_e: float = 1.0  # [-] efficiency: losing 10 % speed over the horizon = one lane change
    w_it: float = 0.5  # [-] integrity: a pair split over two lanes loses ln 2 = 0.69 (x 0.5 each)
    # [-] J_tr: a member a lane away (lateral error 1) weighs as much as 2.5 lane changes
    w_er: float = 0.5
    # [1/PDI] GRDF-GT: a member in another lane costs ~2 k_l = 20 of PDI (SPEC), which is
    # then weighed like J_tr's lateral error of one lane: w_er / 20
    w_pdi: float = 0.025
    w_lc: float = 0.1  # [-] cost of a new lane change (MOBIL-like threshold, see docstring)
    # [-] cost of aborting a lane change: it reverses a lateral motion that the followers and
    # the target lane's traffic already react to; 0.5 = the J_s lost when the TTC term drops
    # by half over the whole horizon, so only a real threat turns a CAV back
    w_abort: float = 0.5
    w_ris: float = 2.0  # [-] the field reaches 0.1-0.3 only with bodies a few metres apart
    # [-] TTC and distance parts of J_s, each normalised to [0, 1]: equal weights, as a
    # closing car and a short gap are the same threat seen two ways
    k_tau: float = 1.0
    k_d: float = 1.0
    ttc_cap: float = 6.0  # [s] TTCs beyond are safe (the trigger acts below 4 s)
    member_gap: float = 5.0  # [m] safe bumper gap behind a member (d_target - length, CACC)
    gap_jam: float = 3.0  # [m] safe bumper gap to others: the planner's obstacle_gap ...
    gap_time: float = 1.0  # [s] ... plus its obstacle_time_gap times own speed
    speed_scale: float = 25.0  # [m/s] J_e = speed / this (the platoon's cruising speed)
    d_target: float = 10.0  # [m] Eq. 26 spacing between rear axles (SPEC)
    spacing_scale: float = 10.0  # [m] spacing error normaliser (d_target)
    k_y: float = 1.0  # [-] Eq. 26 lateral weight: one lane off = one d_target of spacing off
    lateral_scale: float = 4.0  # [m] lateral error normaliser (a lane width)
    k_v: float = 1.0  # [-] Eq. 26 speed weight: 5 m/s off = one d_target of spacing off
    speed_error_scale: float = 5.0  # [m/s] speed error normaliser: closes a 10 m gap in 2 s
    # [-] an unreachable member (PDI = inf) counts as this: 5 lane detours (2 k_l each), more
    # than any reachable layout of an 8-CAV platoon on 5 lanes, and finite for the solvers
    pdi_cap: float = 100.0
    risk: RiskFieldParams = field(default_factory=RiskFieldParams)
    pdi: PDIParams = field(default_factory=PDIParams)

    def __post_init__(self) -> None:
        for name in ("w_s", "w_e", "w_it", "w_er", "w_pdi", "w_lc", "w_abort", "w_ris", "k_tau", "k_d",
                     "k_y", "k_v"):  # fmt: skip
            check_range(name, getattr(self, name), 0.0, 100.0)
        for name in ("ttc_cap", "member_gap", "speed_scale", "d_target", "spacing_scale",
                     "lateral_scale", "speed_error_scale", "pdi_cap"):  # fmt: skip
            check_range(name, getattr(self, name), 0.0, 1000.0, low_open=True)
        check_range("gap_jam", self.gap_jam, 0.0, 100.0)
        check_range("gap_time", self.gap_time, 0.0, 10.0)


class ProfitTable(NamedTuple):
    """Per-CAV profits (A, n) and their weighted parts, for the rows of a prediction."""

    profits: FloatArray  # total J per CAV
    terms: dict[str, FloatArray]  # weighted parts: safety, efficiency, integrity, formation, lane_change


@lru_cache(maxsize=16)
def _self_shift(n: int) -> FloatArray:
    """(n, 1, 1, n) read-only: ``_SELF`` where a member's column is the member itself."""
    out = (_SELF * np.eye(n))[:, None, None, :]
    out.setflags(write=False)
    return out


def _risk(pred: JointPrediction, others: OthersPrediction, view: GameView,
          prm: RiskFieldParams) -> FloatArray:
    """(K, A, n) normalised risk field (Eq. 12: strongest kernel over the objects / the
    normaliser, capped at 1) at each CAV's body centre from every other vehicle and member."""
    k1 = slice(1, None)
    x, y, vx, vy = pred.x[k1], pred.y[k1], pred.vx[k1], pred.vy[k1]  # (K, A, n)
    kk, a_rows, n = x.shape
    xc = x + (0.5 * view.length - view.rear_overhang)
    m = others.x.shape[1]
    # objects first, so the max over them is elementwise: the other vehicles (first M) and
    # the members (last n) of each row, (4, M+n, K, A, 1): x (body centre), y, vx, vy
    # (np.array of same-shape arrays: np.stack's copy without its Python wrapper)
    obj = np.empty((4, m + n, kk, a_rows, 1))
    if m:
        ox = others.x[k1] + (0.5 * view.others.length - view.rear_overhang)
        obj[:, :m] = np.array((ox, others.y[k1], others.vx[k1], others.vy[k1])
                              ).transpose(0, 2, 1)[..., None, None]  # fmt: skip
    obj[:, m:, :, :, 0] = np.array((xc, y, vx, vy)).transpose(0, 3, 1, 2)
    rx = xc[None] - obj[0]  # from object to ego, (M+n, K, A, n)
    rx[m:] += _self_shift(n)  # a CAV is no risk to itself: put itself far away
    ry = y[None] - obj[1]
    dist = np.hypot(rx, ry)
    # closing speed (v_o - v) . r / |r| (on top of it: dot = 0), in place (operands commute)
    dot = obj[2] - vx[None]
    dot *= rx
    ry *= obj[3] - vy[None]
    dot += ry
    dot /= np.maximum(dist, 1e-9)
    e = np.maximum.reduce(kinetic_field(dist, dot, prm), axis=0, initial=0.0)
    e *= _inv_normaliser(prm)
    return np.minimum(e, 1.0, out=e)


@lru_cache(maxsize=16)
def _inv_normaliser(prm: RiskFieldParams) -> float:
    """1 / the Eq. 12 normaliser (:func:`grdf.risk.field.field_normaliser`)."""
    return 1.0 / field_normaliser(prm)


def _times(w: float, a: FloatArray) -> FloatArray:
    """w a, without the product for a unit weight (1.0 * a is a, bit for bit)."""
    return a if w == 1.0 else w * a


def _mean_steps(a: FloatArray) -> FloatArray:
    """Mean over the leading (step) axis: ndarray.mean's sum and division, without its wrapper."""
    return np.add.reduce(a, axis=0) / a.shape[0]


def safety(pred: JointPrediction, others: OthersPrediction, view: GameView,
           p: ProfitParams) -> FloatArray:
    """(A, n) J_s (Eq. 23 as read in the module docstring), unweighted:
    :func:`safety_numpy`'s steps compiled (:mod:`grdf.game.profits_kernel`, the same
    doubles) when numba is installed."""
    from grdf import jit

    if not jit.JIT:
        return safety_numpy(pred, others, view, p)
    from grdf.game.profits_kernel import safety_steps

    prm, later = p.risk, slice(1, None)
    ox = others.x[later] + (0.5 * np.asarray(view.others.length) - view.rear_overhang)
    c = np.array([0.5 * view.length - view.rear_overhang, p.w_ris, p.k_tau, p.k_d, p.ttc_cap,
                  p.member_gap, p.gap_jam, p.gap_time, prm.grm, prm.d_min, prm.k1, prm.k2,
                  prm.v_cap, _inv_normaliser(prm), _SELF], dtype=np.float64)  # fmt: skip
    x, y, vx, vy, gap, closing, front, oy, ovx, ovy = (np.ascontiguousarray(a[later]) for a in (
        pred.x, pred.y, pred.vx, pred.vy, pred.gap, pred.closing, pred.front_member, others.y,
        others.vx, others.vy))  # fmt: skip
    steps = safety_steps(x, y, vx, vy, gap, closing, front,
                         np.ascontiguousarray(ox, dtype=np.float64), oy, ovx, ovy, c)
    return _mean_steps(steps)


def safety_numpy(pred: JointPrediction, others: OthersPrediction, view: GameView,
                 p: ProfitParams) -> FloatArray:
    """:func:`safety` in NumPy steps on whole arrays (the compiled loop's reference)."""
    gap, closing = pred.gap[1:], pred.closing[1:]
    closes = closing > 1e-9  # a finite gap over a positive speed: no division warning
    ttc = np.where(closes, np.maximum(gap, 0.0) / np.where(closes, closing, 1.0), np.inf)
    ttc_part = np.minimum(ttc, p.ttc_cap, out=ttc)
    ttc_part /= p.ttc_cap
    d_safe = np.where(pred.front_member[1:], p.member_gap, p.gap_jam + p.gap_time * pred.vx[1:])
    d_part = gap / np.maximum(d_safe, 1e-6, out=d_safe)
    np.maximum(d_part, 0.0, out=d_part)
    np.minimum(d_part, 1.0, out=d_part)
    total = _risk(pred, others, view, p.risk)
    total *= -p.w_ris  # then + the TTC and distance parts, in place (operands commute)
    total += _times(p.k_tau, ttc_part)
    total += _times(p.k_d, d_part)
    return _mean_steps(total)


def efficiency(pred: JointPrediction, p: ProfitParams) -> FloatArray:
    """(A, n) J_e (Eq. 24): mean predicted longitudinal speed, normalised."""
    return _mean_steps(pred.vx[1:]) / p.speed_scale


@lru_cache(maxsize=256)
def _membership_of(groups: tuple[tuple[int, ...], ...], n: int) -> tuple[FloatArray, FloatArray]:
    """(n, C) read-only 0/1 matrix (member i belongs to coalition c) and its (C,) column sums."""
    g = np.zeros((n, len(groups)))
    for c, grp in enumerate(groups):
        g[list(grp), c] = 1.0
    size = g.sum(axis=0)
    g.setflags(write=False)
    size.setflags(write=False)
    return g, size


def _as_groups(groups: Sequence[Sequence[int]]) -> tuple[tuple[int, ...], ...]:
    """Coalitions as a hashable tuple of tuples (the cache key of the per-partition tables)."""
    if isinstance(groups, tuple) and all(type(g) is tuple for g in groups):
        return groups  # type: ignore[return-value]
    return tuple(tuple(int(i) for i in grp) for grp in groups)


def _membership(groups: Sequence[Sequence[int]], n: int) -> FloatArray:
    """(n, C) 0/1 matrix: member i belongs to coalition c."""
    return _membership_of(_as_groups(groups), n)[0]


def integrity(lanes: NDArray[np.int64], groups: Sequence[Sequence[int]], lanes_count: int) -> FloatArray:
    """(A, n) J_it (Eq. 25): minus the entropy of each CAV's coalition over the target lanes."""
    a_rows, n = lanes.shape
    member, size = _membership_of(_as_groups(groups), n)  # (n, C), (C,)
    one_hot = (lanes[:, None, :] == np.arange(lanes_count)[None, :, None]).astype(np.float64)
    p = (one_hot @ member) / size  # (A, L, C) share of each coalition per lane
    h = -np.add.reduce(p * libm.log(np.maximum(p, 1e-300)), axis=1)  # (A, C); p = 0 adds 0 * finite
    return -(h @ member.T)


@lru_cache(maxsize=1024)
def _integrity_of(lanes: bytes, shape: tuple[int, int], groups: tuple[tuple[int, ...], ...],
                  lanes_count: int) -> FloatArray:
    """:func:`integrity` of the (A, n) int64 target lanes given by their bytes (read-only,
    cached: it depends on the lanes of the rows only)."""
    out = integrity(np.frombuffer(lanes, dtype=np.int64).reshape(shape), groups, lanes_count)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=1024)
def _lane_change_of(abort: bytes, new_change: bytes, shape: tuple[int, int], w_abort: float,
                    w_lc: float) -> FloatArray:
    """(A, n) read-only -J_lc of the rows' (A, n) bool abort / new-change tables given by
    their bytes: -w_abort for an abort, else -w_lc for a new lane change (cached)."""
    ab = np.frombuffer(abort, dtype=bool).reshape(shape)
    nc = np.frombuffer(new_change, dtype=bool).reshape(shape)
    out = -np.where(ab, w_abort, np.where(nc, w_lc, 0.0))
    out.setflags(write=False)
    return out


@lru_cache(maxsize=256)
def _predecessors_of(groups: tuple[tuple[int, ...], ...], n: int) -> NDArray[np.int64]:
    """(n,) read-only: the member ahead of each CAV in its coalition (-1 for leaders)."""
    pred = np.full(n, -1, dtype=np.int64)
    for grp in groups:
        for a, b in zip(grp[:-1], grp[1:], strict=True):
            pred[b] = a
    pred.setflags(write=False)
    return pred


@lru_cache(maxsize=256)
def _predecessor_columns(groups: tuple[tuple[int, ...], ...], n: int
                         ) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    """(n,) read-only: whether each CAV has a coalition predecessor, and its column (0: none)."""
    pr = _predecessors_of(groups, n)
    has = pr >= 0
    col = np.where(has, pr, 0)
    has.setflags(write=False)
    col.setflags(write=False)
    return has, col


def _predecessors(groups: Sequence[Sequence[int]], n: int) -> NDArray[np.int64]:
    """(n,) the member ahead of each CAV in its coalition (-1 for coalition leaders)."""
    return _predecessors_of(_as_groups(groups), n)


def tracking(pred: JointPrediction, groups: Sequence[Sequence[int]], p: ProfitParams) -> FloatArray:
    """(A, n) J_tr (Eq. 26): minus the end-of-horizon errors to the coalition predecessor."""
    has, q = _predecessor_columns(_as_groups(groups), pred.x.shape[2])
    # |x_p - x_i - d_target| / spacing_scale + k_y |y_p - y_i| / lateral_scale + k_v |v_p - v_i|
    # / speed_error_scale, summed left to right in place
    parts = []
    for a, d, w, scale in ((pred.x[-1], p.d_target, 1.0, p.spacing_scale),
                           (pred.y[-1], 0.0, p.k_y, p.lateral_scale),
                           (pred.vx[-1], 0.0, p.k_v, p.speed_error_scale)):  # fmt: skip
        e = a.take(q, axis=1)
        e -= a
        if d:  # (x - 0.0 is x)
            e -= d
        e = _times(w, np.abs(e, out=e))
        e /= scale
        parts.append(e)
    err = parts[0]
    err += parts[1]
    err += parts[2]
    return np.where(has[None, :], -err, 0.0)


def pdi_formation(pred: JointPrediction, others: OthersPrediction, groups: Sequence[Sequence[int]],
                  view: GameView, p: ProfitParams) -> FloatArray:
    """(A, n) -PDI(S) / n_S of every CAV's coalition in the predicted end layout (GRDF-GT):
    the PDI graphs of all rows of a coalition in one pass (:func:`grdf.pdi.batch.pdi_rows`;
    the other vehicles and the members outside S are obstacles)."""
    a_rows, n = pred.x.shape[1:]
    out = np.zeros((a_rows, n))
    x, y = pred.x[-1], pred.y[-1]  # (A, n)
    xo = np.broadcast_to(others.x[-1], (a_rows, others.x.shape[1]))
    yo = np.broadcast_to(others.y[-1], (a_rows, others.y.shape[1]))
    for grp in groups:
        if len(grp) < 2:
            continue  # a lone CAV's PDI is 0
        g = list(grp)
        rest = [i for i in range(n) if i not in grp]
        value = pdi_rows(x[:, g], y[:, g], np.concatenate([xo, x[:, rest]], axis=1),
                         np.concatenate([yo, y[:, rest]], axis=1), view.lanes_count,
                         view.lane_width, p.pdi)  # fmt: skip
        out[:, g] = (-np.minimum(value, p.pdi_cap) / len(grp))[:, None]
    return out


def profit_table(
    pred: JointPrediction,
    others: OthersPrediction,
    view: GameView,
    lanes: NDArray[np.int64],
    new_change: NDArray[np.bool_],
    abort: NDArray[np.bool_],
    groups: Sequence[Sequence[int]],
    formation: str,
    p: ProfitParams,
) -> ProfitTable:
    """J of every CAV in every row: J_sp (formation ``"none"``) or J_mg (Eq. 22)."""
    if formation not in FORMATIONS:
        raise ConfigError("formation", formation, f"one of {', '.join(FORMATIONS)}")
    g = _as_groups(groups)
    lanes = np.asarray(lanes, dtype=np.int64)
    terms = {
        "safety": _times(p.w_s, safety(pred, others, view, p)),
        "efficiency": _times(p.w_e, efficiency(pred, p)),
        "integrity": p.w_it * _integrity_of(lanes.tobytes(), lanes.shape, g, view.lanes_count),
        "lane_change": _lane_change_of(np.asarray(abort, dtype=bool).tobytes(),
                                       np.asarray(new_change, dtype=bool).tobytes(), lanes.shape,
                                       p.w_abort, p.w_lc).copy(),
    }
    if formation == "tracking":
        terms["formation"] = p.w_er * tracking(pred, g, p)
    elif formation == "pdi":
        terms["formation"] = p.w_pdi * pdi_formation(pred, others, g, view, p)
    else:
        terms["formation"] = np.zeros_like(terms["safety"])
    return ProfitTable(sum(terms.values()), terms)  # type: ignore[arg-type]
