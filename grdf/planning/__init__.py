"""grdf.planning: the lattice motion planner of the execution layer (Section III.B)."""

from grdf.planning.batch import plan_batch
from grdf.planning.checks import check_collisions, starts_behind
from grdf.planning.lattice import brake_profiles, emergency_trajectory, plan, time_grid
from grdf.planning.polynomials import (
    PolyEval,
    evaluate,
    jerk_integral,
    quartic_coeffs,
    quintic_coeffs,
)
from grdf.planning.prediction import Boxes, predict_boxes, predict_constant_accel, predict_lateral
from grdf.planning.types import (
    Decision,
    FollowTarget,
    FrenetState,
    LatticeParams,
    PlanResult,
    Surroundings,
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
    "brake_profiles",
    "check_collisions",
    "emergency_trajectory",
    "evaluate",
    "jerk_integral",
    "plan",
    "plan_batch",
    "predict_boxes",
    "predict_constant_accel",
    "predict_lateral",
    "quartic_coeffs",
    "quintic_coeffs",
    "starts_behind",
    "time_grid",
]
