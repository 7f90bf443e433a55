"""SiPLC and SuPLC: the paper's two cooperative platoon lane-change baselines.

Both decide lateral moves for the whole platoon at the planning rate, with the shared
trigger of :mod:`grdf.baselines.trigger`, and drive every car through the execution
layer (:class:`grdf.control.platoon.ExecutionController`): the decision is a target lane
and a reference vehicle (the predecessor) per CAV.

- **SiPLC** (simultaneous, Hsu & Liu): when the trigger fires and the target lane has
  room for the *whole* platoon at once (no vehicle beside it, safe gaps ahead of the
  leader and behind the last member), every member gets the new target lane in the same
  decision step and keeps its formation; otherwise it keeps its lane and follows.
- **SuPLC** (successive, "like a snake", Wang et al. 2022): the leader changes first
  when there is a gap for one car; then each follower, once the member ahead of it is
  across, changes into the gap behind it when that gap is safe for one car; members not
  yet across keep following in the old lane.

Neither has any response to a cut-in beyond the execution layer's car following and
braking (SPEC, "Methods to compare").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grdf.baselines.trigger import GapParams, TriggerParams, evaluate_trigger, gap_is_safe
from grdf.control.platoon import ExecutionController, ExecutionParams
from grdf.errors import ConfigError, check_range
from grdf.sim.config import SimConfig
from grdf.sim.interface import ControlInput


@dataclass(frozen=True)
class CooperativeParams:
    """Parameters shared by SiPLC and SuPLC."""

    trigger: TriggerParams = field(default_factory=TriggerParams)
    gap: GapParams = field(default_factory=GapParams)
    decide_every: int = 3  # [steps] decision period (the execution layer's planning period)
    arrived_tolerance: float = 0.8  # [m] |y - lane centre| under which a member is "across"

    def __post_init__(self) -> None:
        if not isinstance(self.decide_every, int) or not 1 <= self.decide_every <= 100:
            raise ConfigError("decide_every", self.decide_every, "an integer in [1, 100]")
        check_range("arrived_tolerance", self.arrived_tolerance, 0.05, 2.0)


class CooperativeLaneChange:
    """Common machinery: trigger, decision period, bookkeeping, the execution layer."""

    name = "cooperative"

    def __init__(self, params: CooperativeParams | None = None,
                 execution: ExecutionParams | None = None) -> None:
        self.params = params or CooperativeParams()
        self.exec = ExecutionController(execution)
        # per-episode state, sized and set by reset()
        self.target_lanes = np.zeros(0, dtype=np.int64)  # [-] target lane per member
        self.reference = np.zeros(0, dtype=np.int64)  # [-] reference vehicle slot per member
        self.change_started: list[list[float]] = []  # per member, times its target changed
        self.triggers: list[tuple[float, str, int]] = []  # (time [s], reason, target lane)
        self.manoeuvre_lane = -1  # [-] target lane of the manoeuvre under way, -1: none
        self.last_change_end = -np.inf  # [s] when the latest manoeuvre ended

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """New episode: everyone keeps the start lane and follows its predecessor."""
        self.exec.reset(inp, rng)
        pl = inp.platoon
        self.target_lanes = inp.lane[pl].astype(np.int64).copy()
        self.reference = np.concatenate([[-1], pl[:-1]]).astype(np.int64)
        self.change_started = [[] for _ in range(pl.size)]
        self.triggers = []
        self.manoeuvre_lane = -1
        self.last_change_end = -np.inf
        self._apply(inp)

    def _apply(self, inp: ControlInput) -> None:
        self.exec.set_decisions(self.target_lanes.copy(), self.reference.copy())

    def _set_target(self, inp: ControlInput, k: int, lane: int) -> None:
        if self.target_lanes[k] != lane:
            self.target_lanes[k] = lane
            self.change_started[k].append(float(inp.time))

    def _across(self, inp: ControlInput, k: int, lane: int) -> bool:
        i = int(inp.platoon[k])
        return bool(abs(inp.y[i] - lane * inp.lane_width) < self.params.arrived_tolerance)

    def _may_trigger(self, inp: ControlInput) -> int:
        """Target lane if the shared trigger fires now (and no manoeuvre runs), else -1."""
        if self.manoeuvre_lane >= 0:
            return -1
        if inp.time - self.last_change_end < self.params.trigger.cooldown:
            return -1
        current = int(inp.lane[inp.platoon[0]])
        trig = evaluate_trigger(inp, current, self.params.trigger)
        if not trig.fire:
            return -1
        self.triggers.append((float(inp.time), trig.reason, trig.target_lane))
        return trig.target_lane

    def decide(self, inp: ControlInput) -> None:
        """Update ``target_lanes`` (method specific)."""
        raise NotImplementedError

    @property
    def execution(self) -> ExecutionController:
        """The execution layer that drives the members."""
        return self.exec

    def prepare(self, inp: ControlInput) -> bool:
        """The decision part of :meth:`act`: decide at the decision period and pass a
        change to the execution layer (always True: the execution layer drives)."""
        if inp.step % self.params.decide_every == 0:
            before = self.target_lanes.copy()
            self.decide(inp)
            if not np.array_equal(before, self.target_lanes):
                self._apply(inp)
        return True

    def act(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """Decide at the decision period, then let the execution layer drive."""
        self.prepare(inp)
        return self.exec.act(inp)


class SiPLC(CooperativeLaneChange):
    """Simultaneous platoon lane change: all members at once, or none."""

    name = "siplc"

    def decide(self, inp: ControlInput) -> None:
        """All members to the target lane in one step when the whole platoon fits."""
        pl = inp.platoon
        if self.manoeuvre_lane >= 0:
            if all(self._across(inp, k, self.manoeuvre_lane) for k in range(pl.size)):
                self.manoeuvre_lane = -1
                self.last_change_end = float(inp.time)
            return
        lane = self._may_trigger(inp)
        if lane < 0:
            return
        x_front, x_rear = float(inp.x[pl[0]]), float(inp.x[pl[-1]])
        if gap_is_safe(inp, lane, x_front, x_rear, float(inp.speed[pl[0]]), self.params.gap):
            self.manoeuvre_lane = lane
            for k in range(pl.size):
                self._set_target(inp, k, lane)


class SuPLC(CooperativeLaneChange):
    """Successive platoon lane change: leader first, then each follower behind its predecessor."""

    name = "suplc"

    def decide(self, inp: ControlInput) -> None:
        """Leader first when it fits; then followers one by one into the gap behind the
        member ahead, each needing a gap for one car."""
        pl = inp.platoon
        lane = self.manoeuvre_lane
        if lane < 0:
            lane = self._may_trigger(inp)
            if lane < 0:
                return
            i = int(pl[0])
            if gap_is_safe(inp, lane, float(inp.x[i]), float(inp.x[i]), float(inp.speed[i]),
                           self.params.gap):
                self.manoeuvre_lane = lane
                self._set_target(inp, 0, lane)
            return
        for k in range(1, pl.size):
            if self.target_lanes[k] == lane:
                continue
            if not self._across(inp, k - 1, lane):
                return  # wait for the member ahead to be across
            i = int(pl[k])
            if gap_is_safe(inp, lane, float(inp.x[i]), float(inp.x[i]), float(inp.speed[i]),
                           self.params.gap):
                self._set_target(inp, k, lane)
            return  # one member per decision step, in order
        if all(self._across(inp, k, lane) for k in range(pl.size)):
            self.manoeuvre_lane = -1
            self.last_change_end = float(inp.time)


def _params(cfg: SimConfig) -> tuple[CooperativeParams, ExecutionParams]:
    """The baselines' parameters for a scenario: its platoon's speed and spacing."""
    p = cfg.platoon
    return (CooperativeParams(trigger=TriggerParams(reference_speed=p.speed)),
            ExecutionParams(d_target=p.spacing, default_speed=p.speed))


def make_siplc(cfg: SimConfig) -> SiPLC:
    """SiPLC configured for a scenario (its platoon's reference speed and spacing)."""
    return SiPLC(*_params(cfg))


def make_suplc(cfg: SimConfig) -> SuPLC:
    """SuPLC configured for a scenario (its platoon's reference speed and spacing)."""
    return SuPLC(*_params(cfg))
