"""The trained upper layer as a configuration source: GRDF, GRDF-GT and RRL without torch.

:class:`PolicySource` is a :class:`~grdf.control.reorganise.ConfigurationSource`: every
decision period it builds the observation the policy was trained on (the env's
:func:`~grdf.rl.reorg_env.reorg_observation`, with the same kinematics and reorganisation
state, through the env's :class:`~grdf.rl.reorg_env.UpperObserver`) and runs the NumPy policy
(:mod:`grdf.rl.policy`) on it.  :func:`policy_controller` puts it in front of the lower layer
the policy was trained with, as the env does, so ``grdf evaluate --method grdf`` drives the
platoon as training did.  The shipped policies live in ``grdf/rl/policies/<method>.npz`` +
``.json`` (``scripts/train_policies.sh`` makes them).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from grdf.config_dict import from_mapping
from grdf.control.reorganise import ReorganisingController
from grdf.errors import ConfigError, InputError
from grdf.game.configurations import n_configurations
from grdf.rl.observation import FEATURES
from grdf.rl.policy import NumpyPolicy, load_policy
from grdf.rl.reorg_env import ReorgEnvConfig, UpperObserver, reorganiser_for
from grdf.rl.shipped import shipped_policy
from grdf.sim.config import SimConfig
from grdf.sim.interface import ControlInput

# the ReorgEnvConfig fields that shape what a policy sees and what its action does
POLICY_INPUT_FIELDS = ("decision_period", "lower", "decide_every", "observation", "reorg")


def env_config_of(policy: NumpyPolicy, scenario: str = "cut-in") -> ReorgEnvConfig:
    """The parts of the training env's configuration that shape the policy's input."""
    per_scenario: dict[str, Any] = dict(policy.metadata.get("env_config") or {})
    # one entry per training scenario; they differ only in the scenario
    doc: dict[str, Any] = next(iter(per_scenario.values()), {})
    if not isinstance(doc, dict) or "lower" not in doc:
        raise ConfigError("policy.env_config", "no 'lower'", "a grdf/PlatoonReorg-v0 policy")
    missing = [k for k in POLICY_INPUT_FIELDS if k not in doc]
    if missing:
        raise ConfigError(f"policy.env_config.{missing[0]}", "missing", "the training env's value")
    return from_mapping(ReorgEnvConfig, {**{k: doc[k] for k in POLICY_INPUT_FIELDS},
                                         "scenario": scenario}, "policy.env_config")


def check_policy_fits(policy: NumpyPolicy, env_cfg: ReorgEnvConfig, cfg: SimConfig,
                      stem: str | Path) -> None:
    """:class:`InputError` naming the policy unless its observation shape and action space
    are those of the env on ``cfg`` (platoon size n: (n + k_nearest + 1, features) in,
    2^(n-1) configurations out)."""
    n = cfg.platoon.size
    shape = (n + env_cfg.observation.k_nearest + 1, len(FEATURES))
    space = policy.action_space
    if policy.observation_shape != shape or space.get("kind") != "discrete" or space.get("n") != n_configurations(n):
        raise InputError("policy", f"{stem} takes observations {list(policy.observation_shape)} and "
                         f"gives {dict(space)}; a platoon of {n} needs {list(shape)} and "
                         f"{n_configurations(n)} discrete configurations")


class PolicySource:
    """Asks a trained policy for the configuration on the env's observation."""

    def __init__(self, policy: NumpyPolicy, config: ReorgEnvConfig) -> None:
        self.policy = policy
        self.config = config
        self.upper = UpperObserver(config)
        self.last_observation: np.ndarray | None = None  # what the policy saw last
        self.last_step = 0
        self.rng = np.random.default_rng(0)

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """New episode: kinematics from ``inp``, one sub-platoon; ``rng`` draws the noise."""
        self.upper.reset(inp)
        self.last_step = int(inp.step)
        self.rng = rng

    def configuration(self, inp: ControlInput) -> int:
        """Settle the reorganisation, observe as the env does, and take the policy's action."""
        steps = int(inp.step) - self.last_step
        if steps > 0:
            self.upper.advance(inp, steps)
            self.last_step = int(inp.step)
        self.last_observation = self.upper.observe(inp, self.rng)
        index = int(self.policy.predict(self.last_observation))
        self.upper.tracker.ask(index, float(inp.time))
        return index


def policy_controller(method: str, cfg: SimConfig,
                      policy: str | Path | None = None) -> ReorganisingController:
    """GRDF, GRDF-GT or RRL: the (shipped, or given) policy over its lower layer."""
    stem = policy if policy is not None else shipped_policy(method)
    pol = load_policy(stem)
    env_cfg = env_config_of(pol)
    if env_cfg.lower != method:
        raise ConfigError("policy", f"{stem}: trained with lower layer {env_cfg.lower!r}",
                          f"a policy of {method!r}")
    check_policy_fits(pol, env_cfg, cfg, stem)
    source = PolicySource(pol, env_cfg)
    return reorganiser_for(env_cfg, cfg, source)
