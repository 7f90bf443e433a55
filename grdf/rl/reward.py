"""The platoon's reward (SPEC, "Upper layer"): R = ws Rs + we Re + wd Rd.

- Rs = wcol rcol + wris rris: rcol = -1 in the step a platoon vehicle collides, else 0
  (the penalty form of Eq. 11); rris = -r_ris, the risk field's platoon risk (Eq. 12).
- Re = mean of v_i / v_max over the platoon.
- Rd = -(|spacing error to d_target| / d_target + |lateral offset| / lane width +
  |speed difference| / v_max), each averaged over consecutive members and capped at 1
  (the paper writes signed errors; SPEC reads them as a penalty on their size).  Given the
  configuration's sub-platoons (``groups``), only consecutive members of one sub-platoon
  count: the upper layer's env scores the formation it asked for, so a split is charged by
  the reorganisation terms (:mod:`grdf.rl.reorg_reward`), not twice by Rd.

The reorganisation terms Rr belong to the upper layer's configuration choice and are
not part of this reward.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from grdf.errors import ConfigError, check_range
from grdf.risk.field import RiskFieldParams, platoon_risk
from grdf.rl.observation import velocities
from grdf.sim.interface import ControlInput, non_members


@dataclass(frozen=True)
class RewardParams:
    """Weights and scales of the platoon reward."""

    w_safety: float = 1.0  # [-] ws
    w_efficiency: float = 0.5  # [-] we
    w_discipline: float = 0.5  # [-] wd
    w_collision: float = 1.0  # [-] wcol
    w_risk: float = 0.5  # [-] wris
    d_target: float = 10.0  # [m] spacing between rear axles of consecutive members
    v_max: float = 40.0  # [m/s] speed normaliser of Re and of the speed differences
    risk: RiskFieldParams = RiskFieldParams()

    def __post_init__(self) -> None:
        for name in ("w_safety", "w_efficiency", "w_discipline", "w_collision", "w_risk"):
            check_range(name, getattr(self, name), 0.0, 100.0)
        check_range("d_target", self.d_target, 0.0, 100.0, low_open=True)
        check_range("v_max", self.v_max, 0.0, None, low_open=True)


class RewardTerms(NamedTuple):
    """The reward of one step and its parts."""

    total: float
    safety: float  # Rs
    efficiency: float  # Re
    discipline: float  # Rd
    risk: float  # r_ris in [0, 1]


def _group_of(groups: Sequence[Sequence[int]], n: int) -> np.ndarray:
    """(n,) the sub-platoon of every platoon position; :class:`ConfigError` unless
    ``groups`` holds every position 0..n-1 exactly once."""
    allowed = f"sub-platoons holding every platoon position 0..{n - 1} exactly once"
    group_of = np.full(n, -1, dtype=np.int64)
    count = 0
    try:
        for g, members in enumerate(groups):
            idx = list(members)
            if not all(isinstance(i, numbers.Integral) and not isinstance(i, bool) and 0 <= i < n
                       for i in idx):
                raise ConfigError("groups", groups, allowed)
            group_of[idx] = g
            count += len(idx)
    except TypeError:
        raise ConfigError("groups", groups, allowed) from None
    if count != n or (group_of < 0).any():
        raise ConfigError("groups", groups, allowed)
    return group_of


def formation_errors(inp: ControlInput, d_target: float,
                     groups: Sequence[Sequence[int]] | None = None) -> tuple[float, float, float]:
    """Mean |spacing error| [m], |lateral offset| [m] and |speed difference| [m/s] between
    consecutive platoon members, of one sub-platoon of ``groups`` when given (contiguous
    groups of platoon positions); zeros when no such pair exists."""
    pl = np.asarray(inp.platoon)
    pair = np.ones(max(pl.size - 1, 0), dtype=bool)
    if groups is not None:
        group_of = _group_of(groups, pl.size)
        pair = group_of[:-1] == group_of[1:]
    if not pair.any():
        return 0.0, 0.0, 0.0
    front, back = pl[:-1][pair], pl[1:][pair]
    spacing = np.abs(inp.x[front] - inp.x[back] - d_target)
    lateral = np.abs(inp.y[front] - inp.y[back])
    speed = np.abs(inp.speed[front] - inp.speed[back])
    return float(spacing.mean()), float(lateral.mean()), float(speed.mean())


def _points(x: np.ndarray, y: np.ndarray, idx: np.ndarray) -> np.ndarray:
    return np.stack([x[idx], y[idx]], 1)


def platoon_reward(inp: ControlInput, collided: bool, params: RewardParams,
                   groups: Sequence[Sequence[int]] | None = None) -> RewardTerms:
    """R = ws Rs + we Re + wd Rd for the platoon in ``inp``; ``collided``: a platoon
    vehicle collided in this step; ``groups``: the sub-platoons Rd scores (module doc)."""
    p = params
    pl = np.asarray(inp.platoon)
    if pl.size == 0:
        raise ConfigError("platoon", "empty", "at least one vehicle")
    if not isinstance(params, RewardParams):
        raise ConfigError("params", params, "a RewardParams")
    others = non_members(inp)
    r_ris = platoon_risk(_points(inp.x, inp.y, pl), velocities(inp, pl),
                         _points(inp.x, inp.y, others), velocities(inp, others), p.risk)
    safety = p.w_collision * (-1.0 if collided else 0.0) - p.w_risk * r_ris
    efficiency = float(np.mean(inp.speed[pl])) / p.v_max
    e_s, e_l, e_v = formation_errors(inp, p.d_target, groups)
    discipline = -(min(e_s / p.d_target, 1.0) + min(e_l / inp.lane_width, 1.0)
                   + min(e_v / p.v_max, 1.0))
    total = p.w_safety * safety + p.w_efficiency * efficiency + p.w_discipline * discipline
    return RewardTerms(float(total), float(safety), efficiency, float(discipline), r_ris)
