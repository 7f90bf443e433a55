"""grdf.control: tracking controllers of the execution layer (Section III.B) and the
reorganising controller that drives it from a lower layer (Section V)."""

from grdf.control.bicycle import BicycleState, lateral_accel, step_bicycle
from grdf.control.lqr import (
    LQRParams,
    apply_actuator_limits,
    follow_accel,
    follow_accel_unlimited,
    follow_gain,
    follow_model,
    lqr_gain,
    track_gain,
    track_model,
    track_speed_unlimited,
    update_speed_integral,
)
from grdf.control.pid import (
    PIDParams,
    SteeringCommand,
    lookahead_errors,
    pid_steering,
    steering_from_lat_accel,
    wrap_angle,
)
from grdf.control.platoon import (
    ExecutionController,
    ExecutionParams,
    frenet_states,
    surroundings,
)
from grdf.control.reorganise import (
    ConfigurationSource,
    DecisionRecord,
    ReorganisingController,
    ReorganisingParams,
)

__all__ = [
    "BicycleState",
    "ConfigurationSource",
    "DecisionRecord",
    "ReorganisingController",
    "ReorganisingParams",
    "ExecutionController",
    "ExecutionParams",
    "LQRParams",
    "PIDParams",
    "SteeringCommand",
    "apply_actuator_limits",
    "follow_accel",
    "follow_accel_unlimited",
    "follow_gain",
    "follow_model",
    "frenet_states",
    "lateral_accel",
    "lookahead_errors",
    "lqr_gain",
    "pid_steering",
    "step_bicycle",
    "steering_from_lat_accel",
    "surroundings",
    "track_gain",
    "track_model",
    "track_speed_unlimited",
    "update_speed_integral",
    "wrap_angle",
]
