"""Names of the methods that can drive the platoon, and how to build each."""

from __future__ import annotations

from collections.abc import Callable

from grdf.baselines.cooperative import make_siplc, make_suplc
from grdf.control.platoon import ExecutionController, ExecutionParams
from grdf.errors import ConfigError
from grdf.sim.config import SimConfig
from grdf.sim.interface import PlatoonController
from grdf.sim.reference import ReferenceController, ReferenceParams


def _reference(cfg: SimConfig) -> PlatoonController:
    return ReferenceController(ReferenceParams(spacing=cfg.platoon.spacing,
                                               reference_speed=cfg.platoon.speed))


def _keep_lane(cfg: SimConfig) -> PlatoonController:
    ctrl = ExecutionController(ExecutionParams(d_target=cfg.platoon.spacing,
                                               default_speed=cfg.platoon.speed))
    ctrl.name = "keep-lane"
    return ctrl


def _registry() -> dict[str, Callable[[SimConfig], PlatoonController]]:
    """keep-lane: the execution layer with its default decisions (keep lane, follow the
    predecessor); reference: the simulator's built-in CACC controller, the same
    behaviour without planner; siplc / suplc: the cooperative lane-change baselines."""
    return {"keep-lane": _keep_lane, "reference": _reference, "siplc": make_siplc,
            "suplc": make_suplc}


def method_names() -> tuple[str, ...]:
    """All method names ``make_controller`` accepts."""
    return tuple(_registry())


def make_controller(name: str, cfg: SimConfig) -> PlatoonController:
    """A fresh controller for method ``name`` configured for ``cfg``."""
    reg = _registry()
    if name not in reg:
        raise ConfigError("method", name, f"one of {', '.join(reg)}")
    return reg[name](cfg)
