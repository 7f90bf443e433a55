"""PID steering: convergence onto a lateral path with the kinematic bicycle."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.control import PIDParams, lateral_accel, pid_steering, step_bicycle, wrap_angle
from grdf.errors import ConfigError

DT = 1.0 / 15.0


def _track_offset(v0: float, offset: float, seconds: float) -> dict[str, np.ndarray]:
    """Drive n=3 vehicles at v0 onto the line y = offset (a step: no feed-forward)."""
    p = PIDParams()
    n = 3
    x, y, psi = np.zeros(n), np.array([0.0, 0.5, -1.0]), np.zeros(n)
    v = np.full(n, v0)
    delta, integ = np.zeros(n), np.zeros(n)
    ys, ds, las = [], [], []
    for _ in range(int(seconds / DT)):
        cmd = pid_steering(y, psi, v, np.zeros(n), delta, np.full(n, offset), np.zeros(n),
                           np.zeros(n), integ, p)  # fmt: skip
        assert np.all(np.abs(cmd.steering - delta) <= p.max_steer_rate * DT + 1e-12)
        delta, integ = cmd.steering, cmd.integral
        x, y, psi, v = step_bicycle(x, y, psi, v, np.zeros(n), delta, DT, p.wheelbase)
        ys.append(y)
        ds.append(delta)
        las.append(lateral_accel(v, delta, p.wheelbase))
    return {"y": np.array(ys), "delta": np.array(ds), "lat": np.array(las), "psi": psi}


@pytest.mark.parametrize("v0", [5.0, 15.0, 30.0])
def test_converges_onto_offset_line(v0: float) -> None:
    h = _track_offset(v0, 1.0, 12.0)
    assert np.all(np.abs(h["y"][-1] - 1.0) < 0.02)
    assert np.all(np.abs(h["psi"]) < 0.01)
    # overshoot of the 1 m step from y=0 stays small
    assert h["y"][:, 0].max() < 1.0 + 0.15
    assert np.abs(h["lat"]).max() <= PIDParams().max_lat_accel + 1e-6


def test_steering_limit_and_standstill() -> None:
    p = PIDParams()
    cmd = pid_steering(np.zeros(2), np.zeros(2), np.array([0.0, 20.0]), np.zeros(2),
                       np.zeros(2), np.array([50.0, 50.0]), np.zeros(2), np.zeros(2),
                       np.zeros(2), p)  # fmt: skip
    assert np.all(np.isfinite(cmd.steering))
    assert np.all(np.abs(cmd.steering) <= p.max_steer_rate * p.dt + 1e-12)
    # saturated or standing: integrator frozen (anti-windup)
    np.testing.assert_array_equal(cmd.integral, [0.0, 0.0])
    assert np.all(np.abs(cmd.lat_accel_cmd) <= p.max_lat_accel)


def test_wrap_angle() -> None:
    np.testing.assert_allclose(wrap_angle(np.array([np.pi + 0.1, -np.pi - 0.1, 0.3])),
                               [-np.pi + 0.1, np.pi - 0.1, 0.3])  # fmt: skip


def test_bad_params_raise() -> None:
    with pytest.raises(ConfigError):
        PIDParams(max_steer=2.0)
    with pytest.raises(ConfigError):
        PIDParams(kp=-1.0)
