"""The upper layer's environment: the action is the platoon configuration (Section IV).

``grdf/PlatoonReorg-v0`` (:class:`PlatoonReorgEnv`): the action is the index of a
configuration of :mod:`grdf.game.configurations` (Eq. 7), ``Discrete(2^(n-1))``, index 0 the
whole platoon.  Each env step is one decision period of ``decision_period`` simulation steps
(default 6 = 0.4 s at 15 Hz, see :class:`ReorgEnvConfig`):

1. the configuration is handed to a :class:`~grdf.control.reorganise.ReorganisingController`
   whose lower layer (``lower``: the coalition game with J_tr for GRDF, with -PDI for
   GRDF-GT, RRL's rules) turns it into lane decisions every ``decide_every`` steps, and whose
   execution layer (lattice planner + LQR/PID) drives the CAVs;
2. after the period the leader observes (Eq. 8, :func:`reorg_observation`) and is rewarded:
   the platoon reward of :mod:`grdf.rl.reward` (Eq. 9-14) plus ``w_r Rr``
   (:mod:`grdf.rl.reorg_reward`, Eq. 15-17), every part in ``info["reward_terms"]``.

Episodes end as ``grdf/Platoon-v0``'s do (terminated when a platoon vehicle collides,
truncated at the duration); ``reset(seed=s)`` fixes an episode bit for bit, and
:class:`PlatoonReorgVectorEnv` steps many of them over one ``SimulatorBatch`` with the same
results as lone envs (tests/rl/test_reorg_env.py).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces

from grdf.control.platoon import ExecutionController, ExecutionParams
from grdf.control.reorganise import ReorganisingController, ReorganisingParams
from grdf.errors import ConfigError, check_int, shown
from grdf.game.configurations import configuration_from_index, n_configurations
from grdf.game.lower_layer import KINDS, make_lower_layer
from grdf.planning.batch import Request
from grdf.rl.env import PlatoonDriver, PlatoonEnv, PlatoonEnvConfig
from grdf.rl.observation import FEATURES, Kinematics, ObservationParams, observe
from grdf.rl.reorg_reward import (
    ReorgRewardParams,
    ReorgTracker,
    leader_ttc,
    reorg_terms,
    road_is_one_subplatoon,
)
from grdf.rl.reward import platoon_reward
from grdf.rl.vector import PlatoonVectorEnv
from grdf.sim.config import SimConfig
from grdf.sim.interface import ControlInput


@dataclass(frozen=True)
class ReorgEnvConfig(PlatoonEnvConfig):
    """A ``PlatoonEnvConfig`` whose action is the configuration, and its lower layer."""

    # [steps] 6 = 0.4 s per upper-layer decision: with the paper's gamma = 0.85 the horizon
    # 1 / (1 - gamma) is ~6.7 decisions = 2.7 s, about one lane change, while a 0.2 s period
    # (the planner's) would see only 1.3 s ahead; two lower-layer decisions per period
    decision_period: int = 6
    lower: str = "grdf"  # "grdf" (game, J_tr), "grdf-gt" (game, -PDI) or "rrl" (rules)
    decide_every: int = 3  # [steps] lower-layer period: 0.2 s, the planning period
    reorg: ReorgRewardParams = field(default_factory=ReorgRewardParams)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.lower not in KINDS:
            raise ConfigError("lower", self.lower, f"one of {', '.join(KINDS)}")
        check_int("decide_every", self.decide_every, 1, 150)
        if not isinstance(self.reorg, ReorgRewardParams):
            raise ConfigError("reorg", self.reorg, "a ReorgRewardParams")


# The extra observation row of the upper layer's own state (docs/reading.md): presence 1, then
# in the columns of FEATURES: x = configuration index / (m - 1), y = 1 while a reorganisation
# runs, vx = its elapsed time / time_scale (capped at 1), ttc = tau0 / ttc_cap.
STATE_ROW = "upper layer: configuration, reorganising, elapsed, tau0"


def state_row(tracker: ReorgTracker, n_config: int, time: float, tau0: float,
              obs: ObservationParams, reorg: ReorgRewardParams) -> np.ndarray:
    """The upper layer's state as one observation row (see ``STATE_ROW``)."""
    row = np.zeros(len(FEATURES), dtype=np.float32)
    row[0] = 1.0
    row[1] = tracker.configuration / max(n_config - 1, 1)
    row[2] = 1.0 if tracker.start is not None else 0.0
    row[3] = min(tracker.elapsed(time) / reorg.time_scale, 1.0)
    row[-1] = min(tau0, obs.ttc_cap) / obs.ttc_cap
    return row


def reorg_observation(inp: ControlInput, kin: Kinematics, tracker: ReorgTracker,
                      config: ReorgEnvConfig, rng: np.random.Generator,
                      tau0: float | None = None) -> np.ndarray:
    """Eq. 8 (members and the K nearest others, :func:`grdf.rl.observation.observe`) with the
    upper layer's state row below; shape (n + K + 1, len(FEATURES)).  ``tau0``: the
    leader's TTC at ``inp`` if known (:func:`leader_ttc`, computed otherwise)."""
    base = observe(inp, kin, config.observation, rng)
    m = n_configurations(int(np.asarray(inp.platoon).size))
    tau0 = leader_ttc(inp) if tau0 is None else tau0
    row = state_row(tracker, m, float(inp.time), tau0, config.observation, config.reorg)
    return np.vstack([base, row[None, :]])


class UpperObserver:
    """What the upper layer keeps between its decisions: the members' kinematics (finite
    differences over the period) and the reorganisation state; the env's driver and
    :class:`grdf.rl.reorg_policy.PolicySource` observe through it, so both see the same."""

    def __init__(self, config: ReorgEnvConfig) -> None:
        self.config = config
        self.tracker = ReorgTracker()
        self.kin: Kinematics | None = None
        self._ttc: tuple[ControlInput, float] | None = None  # (input, its leader's TTC)

    def reset(self, inp: ControlInput) -> None:
        """New episode at ``inp``: fresh kinematics, one sub-platoon."""
        self.kin = Kinematics(inp)
        self.tracker.reset()

    def advance(self, inp: ControlInput, steps: int) -> None:
        """Move to ``inp``, ``steps`` simulation steps later: settle the reorganisation
        (Eq. 20 on the road), then update the kinematics."""
        self.tracker.settle(road_is_one_subplatoon(inp), float(inp.time))
        self._kinematics().update(inp, steps)

    def observe(self, inp: ControlInput, rng: np.random.Generator) -> np.ndarray:
        """The observation at ``inp`` (:func:`reorg_observation`)."""
        return reorg_observation(inp, self._kinematics(), self.tracker, self.config, rng,
                                 self.leader_ttc(inp))

    def leader_ttc(self, inp: ControlInput) -> float:
        """:func:`leader_ttc` at ``inp``, kept for the input last asked about (the env
        asks again at the next decision, on the input it observed)."""
        if self._ttc is None or self._ttc[0] is not inp:
            self._ttc = (inp, leader_ttc(inp))
        return self._ttc[1]

    def _kinematics(self) -> Kinematics:
        if self.kin is None:
            raise RuntimeError("call reset() first")
        return self.kin


class HeldConfiguration:
    """The configuration source of the env: the last action, held for the period."""

    def __init__(self) -> None:
        self.index = 0

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """New episode: one sub-platoon."""
        del inp, rng
        self.index = 0

    def configuration(self, inp: ControlInput) -> int:
        """The held index."""
        del inp
        return self.index


def reorganiser_for(config: ReorgEnvConfig, sim: SimConfig,
                    source: Any) -> ReorganisingController:
    """Lower layer ``config.lower`` + an execution layer fitted to the scenario's platoon."""
    execution = ExecutionController(ExecutionParams(d_target=sim.platoon.spacing,
                                                    default_speed=sim.platoon.speed))
    params = ReorganisingParams(configure_every=config.decision_period,
                                decide_every=config.decide_every)
    return ReorganisingController(source, make_lower_layer(config.lower, sim), execution,
                                  params, name=config.lower)


class ReorgDriver(PlatoonDriver):
    """One episode of the reorganisation env: configuration in, observation and reward out."""

    config: ReorgEnvConfig

    def __init__(self, config: PlatoonEnvConfig, sim_config: SimConfig) -> None:
        if not isinstance(config, ReorgEnvConfig):
            raise ConfigError("config", type(config).__name__, "a ReorgEnvConfig")
        super().__init__(config, sim_config)
        self.source = HeldConfiguration()
        self.reorganiser = reorganiser_for(config, sim_config, self.source)
        self.controller = self.reorganiser.execution
        self.upper = UpperObserver(config)
        self.tracker = self.upper.tracker  # reset in place with the observer
        self.platoon_size = sim_config.platoon.size
        self.n_config = n_configurations(sim_config.platoon.size)
        self._step = (False, 0.0, 0.0)  # (triggered, tau0, mean speed) of the period

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """Start an episode at ``inp`` (the lower and execution layers draw from ``rng``)."""
        self.reorganiser.reset(inp, rng)
        self.upper.reset(inp)
        self.targets = inp.lane[inp.platoon].astype(np.int64)
        self.inp = inp
        self.kin = self.upper.kin

    def check_action(self, action: Any, field: str = "action") -> int:
        """The configuration index ``action``, after the checks of Gymnasium's
        ``Discrete(m).contains``: an integer (Python or NumPy, not bool; a 0-d or one-entry
        integer array too) in [0, m); :class:`ConfigError` naming ``field`` otherwise."""
        a = action
        if isinstance(a, np.ndarray) and a.size == 1 and a.ndim <= 1:
            a = a.reshape(-1)[0]  # a NumPy integer scalar if the dtype is an integer one
        if (not isinstance(a, (int, np.integer)) or isinstance(a, bool)
                or not 0 <= a < self.n_config):
            raise ConfigError(field, shown(action),
                              f"an integer configuration index in [0, {self.n_config})")
        return int(a)

    def take(self, action: Any) -> None:
        """Take the (checked) configuration index of a decision period."""
        inp = self.current()
        self.source.index = int(action)
        triggered = self.tracker.ask(self.source.index, float(inp.time))
        self._step = (triggered, self.upper.leader_ttc(inp),
                      float(np.mean(inp.speed[inp.platoon])))

    def plan_requests(self) -> list[Request] | None:
        """Phase 1 of :meth:`commands`: the lower layer observes and decides at its periods,
        then the execution layer's planner requests (None when it does not replan)."""
        return self.reorganiser.plan_requests(self.current())

    def tracks(self) -> bool:
        """The execution layer always drives (phase 3 is its ``track``)."""
        return True

    def commands_from(self, accel: np.ndarray, steer: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:  # fmt: skip
        """The step's commands: the execution layer's, and the lower layer's target lanes."""
        self.targets = self.reorganiser.target_lanes
        return accel, steer, self.targets

    def observe(self, inp: ControlInput, steps: int, rng: np.random.Generator) -> np.ndarray:
        """Move to ``inp``, settle the reorganisation's state, observe."""
        self.inp = inp
        self.upper.advance(inp, steps)
        return self.upper.observe(inp, rng)

    def first_observation(self, rng: np.random.Generator) -> np.ndarray:
        """The observation at the start of the episode."""
        return self.upper.observe(self.current(), rng)

    def score(self, collided: bool, ended: bool) -> tuple[float, bool, bool, dict[str, Any]]:
        """Eq. 9: ws Rs + we Re + wd Rd + wr Rr of the period just simulated."""
        inp, p = self.current(), self.config.reorg
        groups = configuration_from_index(self.platoon_size, self.tracker.configuration)
        base = platoon_reward(inp, collided, self.config.reward, groups)
        triggered, tau0, speed = self._step
        rr = reorg_terms(triggered=triggered, split=self.tracker.configuration != 0,
                         elapsed=self.tracker.elapsed(float(inp.time)), tau0=tau0,
                         mean_speed=speed, params=p)
        total = base.total + p.w_reorg * rr.total
        terms = {**base._asdict(), "total": float(total), "reorganisation": rr.total,
                 "r_rf": rr.frequency, "r_re": rr.time, "r_ri": rr.incentive, "tau0": rr.tau0}
        terminated = bool(collided)
        info = self.info()
        info["reward_terms"] = terms
        return float(total), terminated, bool(not terminated and ended), info

    def info(self, terms: Any = None) -> dict[str, Any]:
        """The platoon env's info plus the configuration, the lower layer's phase, the road's
        configuration (Eq. 20), triggers so far and Eq. 16's ratio."""
        info = super().info(terms)
        d = self.reorganiser.last_decision
        info.update(configuration=self.tracker.configuration,
                    phase=d.phase if d is not None else "hold",
                    physical=d.physical if d is not None else 0,
                    n_triggers=self.tracker.n_triggers,
                    trigger_frequency=self.tracker.frequency(),
                    reorganising=self.tracker.start is not None)
        return info


class PlatoonReorgEnv(PlatoonEnv):
    """Gymnasium env of the upper layer (module doc)."""

    driver_class = ReorgDriver
    config_class = ReorgEnvConfig

    def __init__(self, config: ReorgEnvConfig | Mapping[str, Any] | None = None,
                 render_mode: str | None = None, **fields: Any) -> None:
        """As :class:`~grdf.rl.env.PlatoonEnv`, with a :class:`ReorgEnvConfig`."""
        super().__init__(config, render_mode, **fields)  # self.config: a ReorgEnvConfig
        n = self.sim.config.platoon.size
        rows = n + self.config.observation.k_nearest + 1
        self.obs_shape = (rows, len(FEATURES))
        self.observation_space = spaces.Box(-1.0, 1.0, self.obs_shape, np.float32)
        self.n_configurations = n_configurations(n)  # [-] 2^(n-1), the action space's size
        self.action_space = spaces.Discrete(self.n_configurations)


class PlatoonReorgVectorEnv(PlatoonVectorEnv):
    """Many ``PlatoonReorgEnv`` episodes over one ``SimulatorBatch``."""

    env_class = PlatoonReorgEnv

    def __init__(self, num_envs: int, config: ReorgEnvConfig | Mapping[str, Any] | None = None,
                 autoreset_mode: Any = "NextStep", **fields: Any) -> None:
        """As :class:`~grdf.rl.vector.PlatoonVectorEnv`, with a :class:`ReorgEnvConfig`."""
        super().__init__(num_envs, config, autoreset_mode, **fields)
