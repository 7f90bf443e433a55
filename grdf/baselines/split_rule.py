"""A fixed configuration rule that runs the lower layer without the upper layer.

Until the PPO upper layer exists, :class:`TriggerSplitSource` plays its part: while the
baselines' lane-change trigger fires (:func:`grdf.baselines.trigger.evaluate_trigger`: a
member's TTC below 4 s, an announced cut-in beside the platoon, or a faster adjacent lane)
and for ``hold`` seconds after it last fired, every CAV is its own sub-platoon (the last
configuration index, (0)(1)...(n-1)); otherwise the platoon is one sub-platoon (index 0),
so the lower layer merges it back.  The registry's ``game-split``, ``game-split-gt`` and
``rrl-split`` drive the three lower layers with it.  :class:`FixedConfigurationSource` always
asks for one configuration; ``game-one`` holds the platoon as one coalition (the grand
coalition's game then decides the platoon's lane changes together).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grdf.baselines.trigger import TriggerParams, evaluate_trigger
from grdf.errors import check_range
from grdf.game.configurations import n_configurations
from grdf.sim.interface import ControlInput

__all__ = ["FixedConfigurationSource", "SplitRuleParams", "TriggerSplitSource"]


@dataclass(frozen=True)
class SplitRuleParams:
    """The trigger and how long a split is held after it."""

    trigger: TriggerParams = field(default_factory=TriggerParams)
    # [s] stay split this long after the trigger last fired: the baselines' cool-down
    # between two platoon lane changes, so a split lasts at least one lane change
    hold: float = 5.0

    def __post_init__(self) -> None:
        check_range("hold", self.hold, 0.0, 120.0)


class TriggerSplitSource:
    """All CAVs split while the trigger fires (and ``hold`` s after), one platoon otherwise."""

    def __init__(self, params: SplitRuleParams | None = None) -> None:
        self.params = params if params is not None else SplitRuleParams()
        self.last_fire = -np.inf
        self.fires: list[tuple[float, str]] = []  # (time, reason) of every firing

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """New episode (the rule draws nothing from ``rng``)."""
        del rng
        self.last_fire = -np.inf
        self.fires = []

    def configuration(self, inp: ControlInput) -> int:
        """The all-split index while split, else 0 (one platoon)."""
        plat = np.asarray(inp.platoon)
        trig = evaluate_trigger(inp, int(inp.lane[plat[0]]), self.params.trigger)
        if trig.fire:
            self.last_fire = float(inp.time)
            self.fires.append((float(inp.time), trig.reason))
        split = float(inp.time) - self.last_fire <= self.params.hold
        return n_configurations(int(plat.size)) - 1 if split else 0


class FixedConfigurationSource:
    """Always the same configuration index (0 = one platoon)."""

    def __init__(self, index: int = 0) -> None:
        self.index = int(index)

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """New episode: check the index against the platoon size."""
        del rng
        n = int(np.asarray(inp.platoon).size)
        check_range("configuration", self.index, 0, n_configurations(n) - 1)

    def configuration(self, inp: ControlInput) -> int:
        """The fixed index."""
        return self.index
