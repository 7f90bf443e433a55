"""Names of the methods that can drive the platoon, and how to build each."""

from __future__ import annotations

from collections.abc import Callable

from grdf.errors import ConfigError
from grdf.sim.config import SimConfig
from grdf.sim.interface import PlatoonController
from grdf.sim.reference import ReferenceController, ReferenceParams


def _keep_lane(cfg: SimConfig) -> PlatoonController:
    return ReferenceController(ReferenceParams(spacing=cfg.platoon.spacing,
                                               reference_speed=cfg.platoon.speed))


def _registry() -> dict[str, Callable[[SimConfig], PlatoonController]]:
    reg: dict[str, Callable[[SimConfig], PlatoonController]] = {"keep-lane": _keep_lane}
    try:  # the cooperative lane-change baselines need the execution layer
        from grdf.baselines.cooperative import make_siplc, make_suplc
    except ImportError:  # pragma: no cover - only while the execution layer is absent
        return reg
    reg["siplc"] = make_siplc
    reg["suplc"] = make_suplc
    return reg


def method_names() -> tuple[str, ...]:
    """All method names ``make_controller`` accepts."""
    return tuple(_registry())


def make_controller(name: str, cfg: SimConfig) -> PlatoonController:
    """A fresh controller for method ``name`` configured for ``cfg``."""
    reg = _registry()
    if name not in reg:
        raise ConfigError("method", name, f"one of {', '.join(reg)}")
    return reg[name](cfg)
