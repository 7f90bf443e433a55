"""The upper layer's reorganisation reward Rr (Eq. 15-17) and the state it needs.

Eq. 15: Rr = w_rf r_rf + w_re r_re + w_ri r_ri, added to the platoon reward of
:mod:`grdf.rl.reward` as ``w_r Rr`` (Eq. 9).  The paper defines the three terms per episode
or loosely; grdf reads them per decision step (docs/reading.md, "Upper layer"):

- r_rf (Eq. 16, N_trigger / N_step): ``-1`` in a decision step that switches the platoon from
  one sub-platoon to several (a *trigger*), else 0.  Summed over an episode it is
  ``-N_trigger``, i.e. ``-N_step`` times Eq. 16's ratio (the ratio itself is in the info).
- r_re (the reorganisation time): ``-t_r / time_scale`` while a reorganisation runs, ``t_r``
  the time since its trigger.  It runs until the configuration is one sub-platoon again and the
  road shows one sub-platoon (Eq. 20), the paper's "successfully completing a reorganisation".
- r_ri (Eq. 17, printed r_rc): ``k_t tau_min / tau0 + k_v sum v_i / v_max`` rewards splitting
  when the leader's TTC ``tau0`` to the vehicle ahead falls toward ``tau_min`` = 2.5 s or when
  efficiency drops.  Read as an *incentive to split when risky*, it is paid only in steps whose
  configuration is a split, and centred so that it is positive below ``tau_neutral`` and
  negative above it (a split in safe, fast traffic costs), and the efficiency part rewards
  splitting when the platoon is slower than ``speed_neutral``:
  ``r_ri = [split] (k_t (tau_min / max(tau0, tau_min) - tau_min / tau_neutral)
  + k_v (speed_neutral - mean v_i) / v_max)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from grdf.errors import ConfigError, check_range
from grdf.game.coalitions import detect_subplatoons
from grdf.risk.ttc import ttc_to_front
from grdf.sim.interface import ControlInput, non_members


@dataclass(frozen=True)
class ReorgRewardParams:
    """Weights and scales of Rr (module doc; each value's reason beside it)."""

    # [-] w_r of Eq. 9: Rr on the same footing as Rs, Re, Rd (weights 1, 0.5, 0.5)
    w_reorg: float = 1.0
    # [-] w_rf: a trigger costs 0.3, about one step of efficiency reward (0.5 x 25/40), so a
    # split must pay off within a few steps of the incentive to be worth it
    w_frequency: float = 0.3
    # [-] w_re: after the 15 s success window a running reorganisation costs 0.1 per step,
    # comparable to the discipline penalty of a split platoon
    w_time: float = 0.1
    # [-] w_ri: at tau0 = tau_min a split earns 0.25 per step, as much as a step of cruising
    w_incentive: float = 0.5
    time_scale: float = 15.0  # [s] r_re = -t_r / time_scale: SPEC's 15 s success window
    tau_min: float = 2.5  # [s] Eq. 17's critical TTC
    # [s] r_ri's TTC part changes sign here: the baselines' trigger fires below 4 s, and a
    # leader 5 s from its front vehicle has time for one lane change (3-4 s)
    tau_neutral: float = 5.0
    k_t: float = 1.0  # [-] Eq. 17
    k_v: float = 0.5  # [-] Eq. 17: efficiency matters half as much as TTC
    # [m/s] r_ri's efficiency part changes sign here: 80 % of the platoon's 25 m/s
    speed_neutral: float = 20.0
    v_max: float = 40.0  # [m/s] as the platoon reward's

    def __post_init__(self) -> None:
        for name in ("w_reorg", "w_frequency", "w_time", "w_incentive", "k_t", "k_v"):
            check_range(name, getattr(self, name), 0.0, 100.0)
        check_range("time_scale", self.time_scale, 0.0, 3600.0, low_open=True)
        check_range("tau_min", self.tau_min, 0.0, 60.0, low_open=True)
        check_range("tau_neutral", self.tau_neutral, self.tau_min, 600.0)
        check_range("v_max", self.v_max, 0.0, None, low_open=True)
        check_range("speed_neutral", self.speed_neutral, 0.0, self.v_max)


class ReorgTerms(NamedTuple):
    """Rr of one decision step and its parts (module doc)."""

    total: float  # w_rf r_rf + w_re r_re + w_ri r_ri
    frequency: float  # r_rf: -1 in a trigger step
    time: float  # r_re: -t_r / time_scale
    incentive: float  # r_ri
    tau0: float  # [s] the leader's TTC to its front vehicle (inf: none closing)


class ReorgTracker:
    """Which configuration is asked, which steps triggered, whether a reorganisation runs."""

    def __init__(self) -> None:
        self.configuration = 0
        self.n_triggers = 0
        self.n_decisions = 0
        self.start: float | None = None  # [s] trigger time of the running reorganisation
        self.durations: list[float] = []  # [s] completed reorganisations

    def reset(self) -> None:
        """New episode: one sub-platoon, nothing running."""
        self.configuration, self.n_triggers, self.n_decisions = 0, 0, 0
        self.start = None
        self.durations = []

    def ask(self, configuration: int, time: float) -> bool:
        """Record the configuration of a decision step; True when it triggers (Eq. 16)."""
        triggered = self.configuration == 0 and configuration != 0
        if triggered:
            self.n_triggers += 1
            if self.start is None:
                self.start = float(time)
        self.configuration = int(configuration)
        self.n_decisions += 1
        return triggered

    def settle(self, road_single: bool, time: float) -> None:
        """A running reorganisation completes when one sub-platoon is asked and on the road."""
        if self.start is not None and self.configuration == 0 and road_single:
            self.durations.append(float(time) - self.start)
            self.start = None

    def elapsed(self, time: float) -> float:
        """[s] time since the running reorganisation's trigger (0 when none runs)."""
        return 0.0 if self.start is None else float(time) - self.start

    def frequency(self) -> float:
        """Eq. 16: N_trigger / N_step so far in the episode."""
        return self.n_triggers / max(self.n_decisions, 1)


def leader_ttc(inp: ControlInput) -> float:
    """[s] tau0: TTC of the platoon leader to the nearest vehicle ahead in its lane."""
    lead = np.asarray(inp.platoon[:1], dtype=np.int64)
    if lead.size == 0:
        raise ConfigError("platoon", "empty", "at least one vehicle")
    centre = np.asarray(inp.lane[lead], dtype=float) * inp.lane_width
    return float(ttc_to_front(inp.x, inp.y, inp.speed, inp.active, lead, centre,
                              inp.lane_width, inp.length[lead])[0])


def road_is_one_subplatoon(inp: ControlInput) -> bool:
    """Eq. 20 on the true state: the members form one physical sub-platoon."""
    pl = np.asarray(inp.platoon, dtype=np.int64)
    others = non_members(inp)
    parts = detect_subplatoons(inp.x[pl], inp.y[pl], other_x=inp.x[others],
                               other_y=inp.y[others], lane_width=inp.lane_width)
    return len(parts) == 1


def incentive(split: bool, tau0: float, mean_speed: float, p: ReorgRewardParams) -> float:
    """r_ri (Eq. 17 as read in the module doc): 0 unless the configuration is a split.
    ``tau0`` [s] in [0, inf] (inf: nothing closing ahead), ``mean_speed`` [m/s] >= 0."""
    check_range("tau0", tau0, 0.0, float("inf"), allow_inf=True)
    check_range("mean_speed", mean_speed, 0.0, None)
    if not split:
        return 0.0
    ttc_part = p.tau_min / max(tau0, p.tau_min) - p.tau_min / p.tau_neutral
    speed_part = (p.speed_neutral - mean_speed) / p.v_max
    return float(p.k_t * ttc_part + p.k_v * speed_part)


def reorg_terms(*, triggered: bool, split: bool, elapsed: float, tau0: float,
                mean_speed: float, params: ReorgRewardParams) -> ReorgTerms:
    """Eq. 15 for one decision step: ``triggered`` (this step split a single platoon),
    ``split`` (its configuration has several sub-platoons), ``elapsed`` [s] of the running
    reorganisation, ``tau0`` [s] and ``mean_speed`` [m/s] when the step was decided."""
    p = params
    check_range("elapsed", elapsed, 0.0, None)
    r_rf = -1.0 if triggered else 0.0
    r_re = -elapsed / p.time_scale
    r_ri = incentive(split, tau0, mean_speed, p)
    total = p.w_frequency * r_rf + p.w_time * r_re + p.w_incentive * r_ri
    return ReorgTerms(float(total), r_rf, float(r_re), r_ri, float(tau0))
