"""What a method decided, from its own decision log (the upper layer's configurations).

A :class:`~grdf.control.reorganise.ReorganisingController` (GRDF, GRDF-GT, RRL and the
fixed-rule lower layers) keeps every lower-layer decision as a
:class:`~grdf.control.reorganise.DecisionRecord`.  From them, beside the Eq. 20 metrics of
:mod:`grdf.eval.metrics` (what the road showed):

- ``decided_splits``: decisions that switched the asked configuration from one sub-platoon
  (index 0) to several: the upper layer's N_trigger (Eq. 16);
- ``decided_formation_times`` [s]: for each such split, the time until the method asked for
  one sub-platoon again *and* its view of the road showed one (``physical`` 0); a split still
  open at the end of the episode has no entry (``decided_open`` counts them);
- ``decisions``: the log itself, compacted to the decisions where the configuration or the
  phase changed: ``[time, configuration name, phase, physical index]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from grdf.control.reorganise import DecisionRecord


def decision_summary(decisions: Sequence[DecisionRecord]) -> dict[str, Any]:
    """The decided splits, their formation times and the compact log (module doc)."""
    splits, open_at = 0, None
    times: list[float] = []
    log: list[list[Any]] = []
    last: tuple[int, str] | None = None
    for d in decisions:
        if (d.configuration, d.phase) != last:
            log.append([round(d.time, 3), d.name, d.phase, d.physical])
            last = (d.configuration, d.phase)
        if open_at is None and d.configuration != 0:
            splits, open_at = splits + 1, d.time
        elif open_at is not None and d.configuration == 0 and d.physical == 0:
            times.append(d.time - open_at)
            open_at = None
    return {"decided_splits": splits, "decided_formation_times": times,
            "decided_open": int(open_at is not None), "decisions": log}


def controller_decisions(controller: object) -> dict[str, Any]:
    """:func:`decision_summary` of a controller that logs decisions; {} for one that does not."""
    decisions = getattr(controller, "decisions", None)
    if not isinstance(decisions, list):
        return {}
    return decision_summary(decisions)
