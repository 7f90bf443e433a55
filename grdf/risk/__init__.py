"""grdf.risk package: driving risk field (Eq. 12) and its heat map."""

from grdf.risk.field import (
    RiskFieldParams,
    closing_speed,
    field_at,
    field_normaliser,
    kinetic_field,
    max_risk_per_vehicle,
    platoon_risk,
)
from grdf.risk.plot import plot_risk_field, risk_field_figure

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
