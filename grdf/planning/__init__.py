"""grdf.planning: the lattice motion planner of the execution layer (Section III.B)."""

from grdf.planning.lattice import (
    Boxes,
    Decision,
    FollowTarget,
    FrenetState,
    LatticeParams,
    PlanResult,
    Surroundings,
    check_collisions,
    emergency_trajectory,
    plan,
    predict_boxes,
    predict_constant_accel,
    time_grid,
)
from grdf.planning.polynomials import (
    PolyEval,
    evaluate,
    jerk_integral,
    quartic_coeffs,
    quintic_coeffs,
)

__all__ = [
    "Boxes",
    "Decision",
    "FollowTarget",
    "FrenetState",
    "LatticeParams",
    "PlanResult",
    "PolyEval",
    "Surroundings",
    "check_collisions",
    "emergency_trajectory",
    "evaluate",
    "jerk_integral",
    "plan",
    "predict_boxes",
    "predict_constant_accel",
    "quartic_coeffs",
    "quintic_coeffs",
    "time_grid",
]
