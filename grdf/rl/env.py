"""The simulator as a Gymnasium environment: one agent drives the whole platoon.

``PlatoonEnv`` wraps a scenario of :mod:`grdf.sim` with the leader's observation
(:mod:`grdf.rl.observation`) and the platoon reward (:mod:`grdf.rl.reward`).  Two
action types:

- ``"lanes"`` (default): ``MultiDiscrete([3] * n)``, per CAV 0 = keep, 1 = change left,
  2 = change right, as the paper's lower layer decides; the execution layer
  (:class:`grdf.control.platoon.ExecutionController`, lattice planner + LQR/PID) drives
  the cars.  Each CAV follows the nearest member ahead that targets the same lane.
- ``"continuous"``: ``Box(-1, 1, (n, 2))``, per CAV acceleration and steering scaled to
  the platoon's limits, held for the decision period.

One env step is ``decision_period`` simulation steps (default 3: 5 Hz at 15 Hz).  The
episode terminates when a platoon vehicle collides and is truncated at the scenario's
duration.  ``reset(seed=s)`` seeds the env's ``np_random``, and that one generator draws
the traffic and the observation noise, so a seed fixes the episode bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

import gymnasium
import numpy as np
from gymnasium import spaces

from grdf.config_dict import config_of, from_mapping
from grdf.control.platoon import ExecutionController, track_together
from grdf.control.together import plan_and_take
from grdf.errors import ConfigError, a_, check_int, check_options, check_range, shown
from grdf.planning.batch import Request
from grdf.rl.observation import FEATURES, Kinematics, ObservationParams, observe
from grdf.rl.reward import RewardParams, platoon_reward
from grdf.sim.config import MAX_DURATION, SimConfig
from grdf.sim.interface import ControlInput
from grdf.sim.scenarios import SCENARIOS, scenario_config
from grdf.sim.simulator import Simulator

ACTION_TYPES = ("lanes", "continuous")
KEEP, LEFT, RIGHT = 0, 1, 2


@dataclass(frozen=True)
class PlatoonEnvConfig:
    """Scenario, action type, timing, observation and reward of a ``PlatoonEnv``."""

    scenario: str = "cut-in"  # one of grdf.sim.scenarios.SCENARIOS
    duration: float = 40.0  # [s] simulated time before truncation
    action_type: str = "lanes"  # "lanes" or "continuous"
    decision_period: int = 3  # [steps] simulation steps per env step
    observation: ObservationParams = field(default_factory=ObservationParams)
    reward: RewardParams = field(default_factory=RewardParams)
    sim: SimConfig | None = None  # replaces scenario_config(scenario, duration=duration)

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise ConfigError("scenario", self.scenario, f"one of {', '.join(SCENARIOS)}")
        if self.action_type not in ACTION_TYPES:
            raise ConfigError("action_type", self.action_type, f"one of {', '.join(ACTION_TYPES)}")
        check_range("duration", self.duration, 0.0, MAX_DURATION, low_open=True)
        check_int("decision_period", self.decision_period, 1, 150)
        for name, cls in (("observation", ObservationParams), ("reward", RewardParams)):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(name, getattr(self, name), a_(cls.__name__))
        if self.sim is not None and not isinstance(self.sim, SimConfig):
            raise ConfigError("sim", self.sim, "a SimConfig or None")
        if self.sim is None:  # the scenario's own checks (duration of one step at least)
            self.sim_config()

    def sim_config(self) -> SimConfig:
        """The simulator's configuration."""
        if self.sim is not None:
            return self.sim
        return scenario_config(self.scenario, duration=self.duration)


C = TypeVar("C", bound=PlatoonEnvConfig)


def env_config_from(cls: type[C], data: Any, field: str = "config", base: C | None = None) -> C:
    """The env configuration ``cls`` of a mapping of its fields
    (:func:`grdf.config_dict.from_mapping`; ``base``'s values, or the defaults, elsewhere),
    where a ``sim`` mapping changes the scenario's own simulator configuration
    (``scenario_config(scenario, duration)``), not SimConfig's defaults: ``{"scenario":
    "hard-brake", "sim": {"frequency": 10.0}}`` is Case 2 at 10 Hz."""
    if isinstance(data, Mapping) and isinstance(data.get("sim"), Mapping):
        plain = from_mapping(cls, {k: v for k, v in data.items() if k != "sim"}, field, base)
        sim = from_mapping(SimConfig, data["sim"], f"{field}.sim", base=plain.sim_config())
        return dataclasses.replace(plain, sim=sim)
    return from_mapping(cls, data, field, base)


def env_config(config: Any, cls: type[C], fields: Mapping[str, Any]) -> C:
    """An env's configuration from its constructor's ``config`` (a ``cls``, a mapping of its
    fields or None) and keyword ``fields`` (``gymnasium.make(ENV_ID, scenario="hard-brake")``),
    which change ``config``'s values; a field given both ways is a :class:`ConfigError`."""
    if not fields:
        return config_of(config, cls, build=env_config_from)
    if isinstance(config, Mapping):
        both = sorted(set(config) & set(fields))
        if both:
            raise ConfigError(both[0], fields[both[0]],
                              "given once: as a keyword or in config, not both")
        return env_config_from(cls, {**config, **fields})
    base = config_of(config, cls, build=env_config_from)
    return env_config_from(cls, fields, base=base)


def lanes_action(action: Any, n: int, field: str = "action") -> np.ndarray:
    """The "lanes" action as an int64 array, after the checks of Gymnasium's
    ``MultiDiscrete([3] * n).contains`` with an integer dtype: a list, tuple or integer
    array of shape (n,) with entries in {0, 1, 2}; :class:`ConfigError` otherwise."""
    a = np.asarray(action) if isinstance(action, (np.ndarray, list, tuple)) else None
    if a is None or a.shape != (n,) or a.dtype.kind not in "iu" or not all(
            0 <= x <= 2 for x in a.tolist()):  # n is a handful: a Python loop is cheapest
        raise ConfigError(field, shown(action),
                          f"{n} integers in {{0, 1, 2}} (keep, left, right), shape ({n},)")
    return a.astype(np.int64, copy=False)


def continuous_action(action: Any, n: int, field: str = "action") -> np.ndarray:
    """The "continuous" action clipped to [-1, 1]: a list, tuple or numeric array of shape
    (n, 2) of finite numbers (Gymnasium's ``Box`` shape; values outside the box are
    clipped, NaN and +-inf rejected); :class:`ConfigError` otherwise."""
    a = np.asarray(action) if isinstance(action, (np.ndarray, list, tuple)) else None
    if (a is None or a.shape != (n, 2) or a.dtype.kind not in "iuf"
            or not all(map(math.isfinite, a.ravel().tolist()))):  # cheaper than np.isfinite
        raise ConfigError(field, shown(action), "finite numbers (acceleration, steering in "
                          f"[-1, 1] per CAV), shape ({n}, 2)")
    return np.clip(a.astype(float, copy=False), -1.0, 1.0)


def lane_targets(action: np.ndarray, lane: np.ndarray, target: np.ndarray,
                 lanes_count: int) -> np.ndarray:
    """New target lane per CAV: a CAV in the middle of a change keeps its target; one in
    its lane moves by the action (0 keep, 1 left = lane - 1, 2 right = lane + 1), never
    off the road."""
    shift = np.select([action == LEFT, action == RIGHT], [-1, 1], 0)
    settled = target == lane
    return np.where(settled, np.clip(lane + shift, 0, lanes_count - 1), target)


def references_for(targets: np.ndarray, platoon: np.ndarray) -> np.ndarray:
    """Reference vehicle of each CAV: the nearest member ahead (platoon order) with the
    same target lane, -1 for none."""
    ref = np.full(targets.size, -1, dtype=np.int64)
    for i in range(1, targets.size):  # a platoon has a handful of members
        ahead = np.flatnonzero(targets[:i] == targets[i])
        if ahead.size:
            ref[i] = platoon[ahead[-1]]
    return ref


class PlatoonDriver:
    """The agent's side of one episode: turns actions into CAV commands for every
    simulation step of a decision period, then observes and scores the result.
    :class:`PlatoonEnv` drives one simulator with it, :class:`grdf.rl.vector.PlatoonVectorEnv`
    one per episode of a batch."""

    def __init__(self, config: PlatoonEnvConfig, sim_config: SimConfig) -> None:
        self.config = config
        self.sim_config = sim_config
        self.controller = ExecutionController()
        self.inp: ControlInput | None = None
        self.kin: Kinematics | None = None
        n = sim_config.platoon.size
        self.targets = np.zeros(n, dtype=np.int64)
        self._held = (np.zeros(n), np.zeros(n))

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """Start an episode at ``inp``."""
        self.controller.reset(inp, rng)
        self.targets = inp.lane[inp.platoon].astype(np.int64)
        self.inp = inp
        self.kin = Kinematics(inp)

    def begin(self, action: Any) -> None:
        """Take the action of a decision period (:meth:`check_action`, then :meth:`take`)."""
        self.take(self.check_action(action))

    def check_action(self, action: Any, field: str = "action") -> Any:
        """``action`` as :meth:`take` needs it (:func:`lanes_action` or
        :func:`continuous_action`); :class:`ConfigError` naming ``field`` if it is bad."""
        n = self.sim_config.platoon.size
        if self.config.action_type == "lanes":
            return lanes_action(action, n, field)
        return continuous_action(action, n, field)

    def take(self, action: Any) -> None:
        """Take a checked action (:meth:`check_action`) for the decision period."""
        inp = self.current()
        pl = inp.platoon
        if self.config.action_type == "lanes":
            self.targets = lane_targets(action, inp.lane[pl], self.targets, inp.lanes_count)
            self.controller.set_decisions(self.targets, references_for(self.targets, pl))
        else:
            a, p = action, self.sim_config.platoon  # a: clipped to [-1, 1]
            accel = np.where(a[:, 0] >= 0, a[:, 0] * p.max_accel, a[:, 0] * p.max_decel)
            self._held = (accel, a[:, 1] * p.max_steering)

    def commands(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Acceleration, steering and target lane of every CAV for the next simulation step
        (:func:`driver_commands` of this driver alone)."""
        return driver_commands([self])[0]

    def plan_requests(self) -> list[Request] | None:
        """Phase 1 of :meth:`commands`: the planner requests of this step (None when the
        execution layer does not replan, or in "continuous" mode)."""
        if self.config.action_type == "lanes":
            return self.controller.plan_requests(self.current())
        return None

    def track_commands(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Phase 2 of :meth:`commands` (after the plans of :meth:`plan_requests` are
        taken): the commands along the current plans."""
        if self.tracks():
            return self.commands_from(*self.controller.track(self.current()))
        return self._held[0], self._held[1], None

    def tracks(self) -> bool:
        """Whether the execution layer drives (its :meth:`ExecutionController.track` gives
        the commands of phase 3): in "lanes" mode."""
        return self.config.action_type == "lanes"

    def commands_from(self, accel: np.ndarray, steer: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:  # fmt: skip
        """The step's commands given the execution layer's accelerations and steering."""
        return accel, steer, self.targets

    def observe(self, inp: ControlInput, steps: int, rng: np.random.Generator) -> np.ndarray:
        """Move to ``inp`` (``steps`` simulation steps later) and observe it."""
        self.inp = inp
        kin = self._kinematics()
        kin.update(inp, steps)
        return observe(inp, kin, self.config.observation, rng)

    def first_observation(self, rng: np.random.Generator) -> np.ndarray:
        """The observation at the start of the episode."""
        return observe(self.current(), self._kinematics(), self.config.observation, rng)

    def score(self, collided: bool, ended: bool) -> tuple[float, bool, bool, dict[str, Any]]:
        """Reward, terminated, truncated and info of the period just simulated."""
        terms = platoon_reward(self.current(), collided, self.config.reward)
        terminated = bool(collided)
        truncated = bool(not terminated and ended)
        return terms.total, terminated, truncated, self.info(terms)

    def info(self, terms: Any = None) -> dict[str, Any]:
        """Time, crash flag, mean platoon speed [m/s], target lanes and (after a step) the
        reward's parts."""
        inp = self.current()
        info: dict[str, Any] = {"time": inp.time, "platoon_crashed": bool(
            np.any(inp.crashed[inp.platoon])), "mean_speed": float(np.mean(
                inp.speed[inp.platoon])), "target_lanes": self.targets.copy()}
        if terms is not None:
            info["reward_terms"] = terms._asdict()
        return info

    def current(self) -> ControlInput:
        """The episode's latest input (after ``reset``)."""
        if self.inp is None:
            raise RuntimeError("call reset() before step()")
        return self.inp

    def _kinematics(self) -> Kinematics:
        if self.kin is None:
            raise RuntimeError("call reset() before step()")
        return self.kin


def driver_commands(drivers: Sequence[PlatoonDriver]
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray | None]]:  # fmt: skip
    """Every driver's commands for the next simulation step, the planner requests of all
    of them solved in one planner call (:func:`grdf.control.together.plan_and_take`) and
    their tracking in one :func:`grdf.control.platoon.track_together` call: bit for bit
    each driver's commands alone (the phases of :meth:`PlatoonDriver.commands`)."""
    plan_and_take([d.controller for d in drivers], [d.current() for d in drivers],
                  [d.plan_requests() for d in drivers])
    tracking = [d for d in drivers if d.tracks()]
    tracked = iter(track_together([d.controller for d in tracking],
                                  [d.current() for d in tracking]))
    return [d.commands_from(*next(tracked)) if d.tracks() else d.track_commands()
            for d in drivers]


class PlatoonEnv(gymnasium.Env):
    """Gymnasium environment of one platoon in a grdf scenario (see the module doc)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}
    driver_class: type[PlatoonDriver] = PlatoonDriver  # a subclass may drive otherwise
    config_class: type[PlatoonEnvConfig] = PlatoonEnvConfig  # what ``config`` must be

    def __init__(self, config: PlatoonEnvConfig | Mapping[str, Any] | None = None,
                 render_mode: str | None = None, **fields: Any) -> None:
        """``config`` (a ``config_class``, a mapping of its fields or None for the defaults)
        with the keyword ``fields`` changed: ``PlatoonEnv(scenario="hard-brake")``."""
        self.config = env_config(config, self.config_class, fields)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError("render_mode", render_mode, "None or 'rgb_array'")
        self.render_mode = render_mode
        self.ended = False  # the episode has terminated or been truncated (reset starts anew)
        self.sim = Simulator(self.config.sim_config())
        n = self.sim.config.platoon.size
        rows = n + self.config.observation.k_nearest
        self.observation_space = spaces.Box(-1.0, 1.0, (rows, len(FEATURES)), np.float32)
        if self.config.action_type == "lanes":
            self.action_space: spaces.Space = spaces.MultiDiscrete([3] * n)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (n, 2), np.float32)
        self.driver = self.driver_class(self.config, self.sim.config)

    @property
    def controller(self) -> ExecutionController:
        """The execution layer that drives the CAVs in ``"lanes"`` mode."""
        return self.driver.controller

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``seed`` (an integer >= 0) seeds ``np_random``, which draws
        the traffic. The env takes no ``options`` (None or ``{}``; any key is refused)."""
        check_options(options, ())
        if seed is not None:
            check_int("seed", seed, 0, None)
            seed = int(seed)  # Gymnasium wants a Python int (np.int64 too is fine here)
        super().reset(seed=seed)
        self.driver.reset(self.sim.reset(self.np_random), self.np_random)
        self.ended = False
        return self.driver.first_observation(self.np_random), self.driver.info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply ``action`` for one decision period; RuntimeError once the episode has ended
        (Gymnasium: after terminated or truncated, call reset)."""
        if self.ended:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset() "
                               "before step()")
        sim, driver = self.sim, self.driver
        driver.begin(action)
        collided, steps = False, 0
        inp = driver.inp
        for _ in range(self.config.decision_period):
            step = sim.step(*driver.commands())
            driver.inp = inp = sim.control_input()
            steps += 1
            collided |= step.platoon_collision
            if collided or sim.step_count >= sim.config.steps:
                break
        assert inp is not None  # begin() has checked that the episode was reset
        obs = driver.observe(inp, steps, self.np_random)
        reward, terminated, truncated, info = driver.score(
            collided, sim.step_count >= sim.config.steps)
        self.ended = terminated or truncated
        return obs, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """An RGB top-down picture of the road around the platoon (``rgb_array`` mode)."""
        if self.render_mode != "rgb_array" or self.driver.inp is None:
            return None
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from grdf.viz.snapshot import draw_frame

        inp, road = self.driver.inp, self.sim.config.road
        fig = Figure(figsize=(8, 0.45 * (road.lanes_count + road.ramp) + 0.8), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        xc = float(inp.x[inp.platoon[0]])
        arrays = {k: getattr(inp, k) for k in ("x", "y", "heading", "length", "width",
                                               "active", "crashed")}
        draw_frame(ax, road, arrays, inp.platoon, self.sim.v.style == 2, (xc - 80.0, xc + 120.0),
                   inp.rear_overhang)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()
