"""grdf.risk package: driving risk field (Eq. 12) and its heat map."""

from __future__ import annotations

from typing import TYPE_CHECKING

from grdf.lazy import lazy_attributes
from grdf.risk.field import (
    RiskFieldParams,
    closing_speed,
    field_at,
    field_normaliser,
    kinetic_field,
    max_risk_per_vehicle,
    platoon_risk,
)

if TYPE_CHECKING:
    from grdf.risk.plot import plot_risk_field, risk_field_figure

_FIGURES = {"plot_risk_field": "grdf.risk.plot", "risk_field_figure": "grdf.risk.plot"}

__all__ = [
    "RiskFieldParams",
    "closing_speed",
    "field_at",
    "field_normaliser",
    "kinetic_field",
    "max_risk_per_vehicle",
    "platoon_risk",
    "plot_risk_field",
    "risk_field_figure",
]

__getattr__ = lazy_attributes(__name__, _FIGURES)  # the figures load matplotlib when used
