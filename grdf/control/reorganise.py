"""Platoon reorganisation as a platoon controller: configuration source -> lower layer -> execution.

:class:`ReorganisingController` is a :class:`~grdf.sim.interface.PlatoonController`, so
``grdf evaluate`` can run it.  Each simulation step it

1. hands the snapshot to the lower layer's ``observe`` (the LLPF messages of Eq. 2: the lower
   layer reads the members through the channel, with its noise and delay);
2. every ``configure_every`` steps asks the :class:`ConfigurationSource` (the PPO policy of
   the upper layer, or a fixed rule until it exists) for the configuration index;
3. every ``decide_every`` steps runs the lower layer on that configuration and, when its
   target lanes or references changed, passes them to the execution layer
   (:meth:`~grdf.control.platoon.ExecutionController.set_decisions`, which replans at once);
4. returns the execution layer's accelerations and steering angles.

Every decision is kept in :attr:`ReorganisingController.decisions` (time, step,
configuration, phase, joint action, flags, solver) for the evaluation to log, and the
current target lanes are exposed as ``target_lanes`` (the simulator shows them as the CAVs'
indicators, and the lower layer reads them back as Eq. 2's l_target).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from grdf.control.platoon import ExecutionController
from grdf.errors import ConfigError
from grdf.game.configurations import configuration_from_index, configuration_name
from grdf.game.decision import LowerDecision, LowerLayer
from grdf.planning.batch import Request
from grdf.sim.interface import ControlInput

__all__ = ["ConfigurationSource", "DecisionRecord", "ReorganisingController", "ReorganisingParams"]


class ConfigurationSource(Protocol):
    """Who picks the configuration: the upper layer's policy, or a rule."""

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """Start an episode."""

    def configuration(self, inp: ControlInput) -> int:
        """Index of the wanted configuration (:mod:`grdf.game.configurations`)."""


@dataclass(frozen=True)
class ReorganisingParams:
    """Decision periods of the reorganising controller."""

    # [steps] the configuration is asked for every this many steps: 3 steps = 0.2 s at 15 Hz,
    # the execution layer's planning period (an upper layer may choose a longer one)
    configure_every: int = 3
    # [steps] the lower layer decides every this many steps: 0.2 s = the planning period, so
    # a decision is planned at once; the baselines (SiPLC, SuPLC) decide at the same rate
    decide_every: int = 3

    def __post_init__(self) -> None:
        for name in ("configure_every", "decide_every"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 1000:
                raise ConfigError(name, v, "an integer in [1, 1000] steps")


class DecisionRecord(NamedTuple):
    """One lower-layer decision, as the evaluation logs it."""

    time: float  # [s]
    step: int  # [-]
    configuration: int  # index asked for
    name: str  # its name, e.g. "(0)(1,2)"
    phase: str  # "hold", "split" or "merge"
    physical: int  # configuration index the road showed (Eq. 20)
    joint_action: tuple[int, ...]  # per CAV 0 keep, 1 left, 2 right
    target_lane: tuple[int, ...]
    flags: tuple[str, ...]
    solver: str


@functools.lru_cache(maxsize=1024)
def _configuration_name(n: int, index: int) -> str:
    """The name of configuration ``index`` of ``n`` vehicles (cached: asked every decision)."""
    return configuration_name(configuration_from_index(n, index))


class ReorganisingController:
    """Configuration source + lower layer + execution layer as one platoon controller."""

    def __init__(
        self,
        source: ConfigurationSource,
        lower: LowerLayer,
        execution: ExecutionController | None = None,
        params: ReorganisingParams | None = None,
        name: str | None = None,
    ) -> None:
        self.source = source
        self.lower = lower
        self.execution = execution if execution is not None else ExecutionController()
        self.params = params if params is not None else ReorganisingParams()
        self.name = name or f"reorganise-{lower.name}"
        self.decisions: list[DecisionRecord] = []
        self.last_decision: LowerDecision | None = None
        self.target_lanes = np.zeros(0, dtype=np.int64)
        self.reference = np.zeros(0, dtype=np.int64)
        self.configuration = 0

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """New episode: every part gets its own generator drawn from ``rng``."""
        seeds = rng.integers(0, 2**63 - 1, size=3)
        self.execution.reset(inp, np.random.default_rng(int(seeds[0])))
        self.source.reset(inp, np.random.default_rng(int(seeds[1])))
        self.lower.reset(inp, np.random.default_rng(int(seeds[2])))
        plat = np.asarray(inp.platoon, dtype=np.int64)
        self.target_lanes = np.asarray(inp.lane[plat], dtype=np.int64).copy()
        self.reference = np.concatenate([[-1], plat[:-1]]).astype(np.int64) if plat.size else plat
        self.configuration = 0
        self.decisions = []
        self.last_decision = None

    def _record(self, inp: ControlInput, d: LowerDecision) -> None:
        n = int(np.asarray(inp.platoon).size)
        name = _configuration_name(n, int(d.configuration))
        self.decisions.append(DecisionRecord(
            float(inp.time), int(inp.step), d.configuration, name, d.phase, d.physical,
            d.joint_action, tuple(int(v) for v in d.target_lane), d.flags, d.solver,
        ))  # fmt: skip

    def _decide(self, inp: ControlInput) -> None:
        """Run the lower layer and pass changed decisions to the execution layer."""
        d = self.lower.decide(inp, self.configuration)
        self.last_decision = d
        self._record(inp, d)
        lanes = np.asarray(d.target_lane, dtype=np.int64)
        ref = np.asarray(d.reference, dtype=np.int64)
        if not (np.array_equal(lanes, self.target_lanes) and np.array_equal(ref, self.reference)):
            self.target_lanes, self.reference = lanes.copy(), ref.copy()
            self.execution.set_decisions(self.target_lanes, self.reference)

    def act(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """Observe, configure and decide at their periods, then let the execution layer drive."""
        if not self.prepare(inp):
            return np.zeros(0), np.zeros(0)
        return self.execution.act(inp)

    def prepare(self, inp: ControlInput) -> bool:
        """The decision part of :meth:`act`: observe, configure and decide at their periods;
        False (and nothing done) for an empty platoon."""
        if np.asarray(inp.platoon).size == 0:
            return False
        self.lower.observe(inp)
        if inp.step % self.params.configure_every == 0:
            self.configuration = int(self.source.configuration(inp))
        if inp.step % self.params.decide_every == 0:
            self._decide(inp)
        return True

    def plan_requests(self, inp: ControlInput) -> list[Request] | None:
        """Phase 1 of :meth:`act` in parts: :meth:`prepare`, then the execution layer's
        planner requests (None when it does not replan at ``inp``); hand their plans to
        ``execution.take_plans``, then call :meth:`track` (a vector env plans many
        controllers' requests in one :func:`grdf.planning.batch.plan_batch` call)."""
        if not self.prepare(inp):
            return None
        return self.execution.plan_requests(inp)

    def track(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """The execution layer's commands along its current plans (last phase of :meth:`act`)."""
        return self.execution.track(inp)
