"""Names of the methods that can drive the platoon, and how to build each.

The names and the help need no simulator: a method's modules are imported when it is first
built, so that the command line (its help, its refusals) starts without them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from grdf.errors import ConfigError
from grdf.rl.policy import policy_paths
from grdf.rl.shipped import METHODS

if TYPE_CHECKING:
    from grdf.control.platoon import ExecutionController
    from grdf.sim.config import SimConfig
    from grdf.sim.interface import PlatoonController


def _reference(cfg: SimConfig) -> PlatoonController:
    from grdf.sim.reference import ReferenceController, ReferenceParams

    return ReferenceController(ReferenceParams(spacing=cfg.platoon.spacing,
                                               reference_speed=cfg.platoon.speed))


def _execution(cfg: SimConfig) -> ExecutionController:
    """The execution layer fitted to ``cfg``'s platoon (spacing, cruising speed)."""
    from grdf.control.platoon import ExecutionController, ExecutionParams

    return ExecutionController(ExecutionParams(d_target=cfg.platoon.spacing,
                                               default_speed=cfg.platoon.speed))


def _keep_lane(cfg: SimConfig) -> PlatoonController:
    ctrl = _execution(cfg)
    ctrl.name = "keep-lane"
    return ctrl


def _siplc(cfg: SimConfig) -> PlatoonController:
    from grdf.baselines.cooperative import make_siplc

    return make_siplc(cfg)


def _suplc(cfg: SimConfig) -> PlatoonController:
    from grdf.baselines.cooperative import make_suplc

    return make_suplc(cfg)


def _fixed_rule(kind: str, name: str, split: bool) -> Callable[[SimConfig], PlatoonController]:
    """The lower layer ``kind`` driven by the trigger split rule (``split``) or held as one
    platoon (grdf/baselines/split_rule.py)."""

    def make(cfg: SimConfig) -> PlatoonController:
        from grdf.baselines.split_rule import (
            FixedConfigurationSource,
            SplitRuleParams,
            TriggerSplitSource,
        )
        from grdf.baselines.trigger import TriggerParams
        from grdf.control.reorganise import ConfigurationSource, ReorganisingController
        from grdf.game.lower_layer import make_lower_layer

        source: ConfigurationSource = (
            TriggerSplitSource(SplitRuleParams(TriggerParams(reference_speed=cfg.platoon.speed)))
            if split else FixedConfigurationSource(0))
        return ReorganisingController(source, make_lower_layer(kind, cfg), _execution(cfg),
                                      name=name)

    return make


def _trained(method: str) -> Callable[[SimConfig], PlatoonController]:
    """The paper's method ``method``: its shipped PPO policy over its lower layer."""

    def make(cfg: SimConfig) -> PlatoonController:
        """The shipped policy of ``method`` over its lower layer, fitted to ``cfg``."""
        from grdf.rl.reorg_policy import policy_controller

        return policy_controller(method, cfg)

    return make


def _registry() -> dict[str, Callable[[SimConfig], PlatoonController]]:
    """keep-lane: the execution layer with its default decisions (keep lane, follow the
    predecessor); reference: the simulator's built-in CACC controller, the same
    behaviour without planner; siplc / suplc: the cooperative lane-change baselines;
    game-split / game-split-gt / rrl-split: the lower layers (coalition game with J_tr, with
    -PDI, RRL's rules) with every CAV its own sub-platoon while the trigger fires;
    game-one: the game with the platoon held as one coalition; grdf / grdf-gt / rrl: the
    paper's methods, the shipped PPO upper layer (grdf/rl/policies) over the game with J_tr,
    with -PDI, and RRL's rules."""
    return {"keep-lane": _keep_lane, "reference": _reference, "siplc": _siplc,
            "suplc": _suplc, "game-split": _fixed_rule("grdf", "game-split", True),
            "game-split-gt": _fixed_rule("grdf-gt", "game-split-gt", True),
            "rrl-split": _fixed_rule("rrl", "rrl-split", True),
            "game-one": _fixed_rule("grdf", "game-one", False),
            "grdf": _trained("grdf"), "grdf-gt": _trained("grdf-gt"), "rrl": _trained("rrl")}


POLICY_SEP = "@"  # "grdf@runs/mine/policy": method grdf driven by the policy at that stem
POLICY_HELP = (f"{'|'.join(METHODS)}{POLICY_SEP}<policy>: that method with your own policy "
               "(the stem of a policy.npz + policy.json written by grdf train)")


def method_names() -> tuple[str, ...]:
    """All method names ``make_controller`` accepts (besides ``method@policy``)."""
    return tuple(_registry())


def _policy_name(name: str) -> tuple[str, str] | None:
    """(method, policy stem) of a name of the form ``method@policy`` with one of the trained
    methods and a non-empty stem, whether its files exist or not; None otherwise."""
    method, sep, stem = name.partition(POLICY_SEP)
    return (method, stem) if sep and method in METHODS and stem else None


def policy_method(name: str) -> tuple[str, str] | None:
    """(method, policy stem) of a name ``method@policy`` naming one of the trained methods
    and an existing policy (.npz + .json); None for any other name."""
    parts = _policy_name(name)
    if parts is None or not all(p.is_file() for p in policy_paths(parts[1])):
        return None
    return parts


def missing_policy(name: str) -> str | None:
    """What is missing when ``name`` is ``method@policy`` of a trained method whose policy
    files do not exist (one line for a refusal); None for any other name."""
    parts = _policy_name(name)
    missing = [] if parts is None else [str(p) for p in policy_paths(parts[1]) if not p.is_file()]
    if parts is None or not missing:
        return None
    return (f"{parts[0]}{POLICY_SEP}<policy> with an existing policy; no file "
            f"{' and no file '.join(missing)}")


def method_refusal(name: str) -> str:
    """Why ``name`` is not a method: its missing policy files, or the names allowed."""
    return missing_policy(name) or f"one of {', '.join(method_names())}, or {POLICY_HELP}"


def is_method(name: str) -> bool:
    """Whether ``make_controller`` builds ``name``: a registry name or ``method@policy``."""
    return name in _registry() or policy_method(name) is not None


def make_controller(name: str, cfg: SimConfig) -> PlatoonController:
    """A fresh controller for method ``name`` configured for ``cfg``; ``grdf@PATH`` (also
    ``grdf-gt@PATH``, ``rrl@PATH``) drives that method with the policy at PATH instead of
    the shipped one."""
    reg = _registry()
    trained = policy_method(name)
    if trained is not None:
        from grdf.rl.reorg_policy import policy_controller

        controller = policy_controller(trained[0], cfg, trained[1])
        controller.name = name
        return controller
    if name not in reg:
        raise ConfigError("method", name, method_refusal(name))
    return reg[name](cfg)
