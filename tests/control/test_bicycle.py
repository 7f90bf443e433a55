"""The kinematic bicycle (grdf.control.bicycle) against its closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.control import lateral_accel, step_bicycle
from grdf.errors import ConfigError

DT = 1.0 / 15.0  # [s] the simulator's step
L = 3.0  # [m] wheelbase


def _drive(steps: int, v: float, a: float, delta: float, psi0: float = 0.0
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, psi, v) after ``steps`` steps from the origin with constant a and delta."""
    x, y, psi, speed = (np.zeros(1), np.zeros(1), np.full(1, psi0), np.full(1, v))
    for _ in range(steps):
        x, y, psi, speed = step_bicycle(x, y, psi, speed, np.full(1, a), np.full(1, delta),
                                        DT, L)
    return x, y, psi, speed


@settings(max_examples=30, deadline=None)
@given(v=st.floats(5.0, 35.0), delta=st.floats(-0.1, 0.1).filter(lambda d: abs(d) > 1e-3),
       psi0=st.floats(-3.0, 3.0))
def test_constant_steering_drives_the_circle_of_radius_l_over_tan_delta(
        v: float, delta: float, psi0: float) -> None:
    """Centre (-R sin psi0, R cos psi0), R = L / tan(delta); after t the heading is
    psi0 + v t tan(delta) / L exactly, and the rear axle is at the exact arc's end point
    within the midpoint rule's error (10 s, N = 150 steps of arc s and turn dpsi): each step
    goes s along the chord of length c = 2R sin(dpsi/2), e = s - c too far, which adds up to
    N e along the arc and about e s N^2 / (2R) outward (1 mm at 12 m/s on R = 48 m; an
    Euler step would be s^2 / 2R = 7 mm outward per step)."""
    steps = 150
    x, y, psi, speed = _drive(steps, v, 0.0, delta, psi0)
    R = L / np.tan(delta)
    s, dpsi = v * DT, v * DT / R
    e = s - 2.0 * R * np.sin(0.5 * dpsi)  # (signs: R and dpsi share delta's)
    radial = abs(e) * s * steps**2 / (2.0 * abs(R))
    cx, cy = -R * np.sin(psi0), R * np.cos(psi0)
    assert np.hypot(x[0] - cx, y[0] - cy) == pytest.approx(abs(R), abs=2.0 * radial + 1e-9)
    heading = psi0 + v * steps * DT * np.tan(delta) / L
    assert np.angle(np.exp(1j * (psi[0] - heading))) == pytest.approx(0.0, abs=1e-9)
    assert speed[0] == pytest.approx(v)
    want = (cx + R * np.sin(heading), cy - R * np.cos(heading))
    assert np.hypot(x[0] - want[0], y[0] - want[1]) <= 2.0 * (steps * abs(e) + radial) + 1e-9
    assert lateral_accel(speed, np.full(1, delta), L)[0] == pytest.approx(v * v / R)


def test_straight_constant_acceleration_is_exact() -> None:
    x, y, psi, speed = _drive(30, 20.0, 1.5, 0.0)  # 2 s
    assert x[0] == pytest.approx(20.0 * 2.0 + 0.5 * 1.5 * 4.0, abs=1e-9)
    assert (y[0], psi[0], speed[0]) == pytest.approx((0.0, 0.0, 23.0), abs=1e-9)


def test_braking_stops_at_v_squared_over_2a_and_stays() -> None:
    """10 m/s at -5 m/s^2 stops after 2 s and v^2 / 2|a| = 10 m, also inside a step,
    and does not back up."""
    x, _, _, speed = _drive(45, 10.0, -5.0, 0.0)  # 3 s
    assert x[0] == pytest.approx(10.0, abs=1e-9) and speed[0] == 0.0
    x, _, _, speed = _drive(45, 10.0, -7.0, 0.0)  # stops at 1.43 s, inside a step
    assert x[0] == pytest.approx(100.0 / 14.0, abs=1e-9) and speed[0] == 0.0


@pytest.mark.parametrize("kw", [{"dt": 0.0}, {"dt": float("nan")}, {"wheelbase": -1.0}])
def test_bad_step_or_wheelbase_is_refused(kw: dict[str, float]) -> None:
    args = {"dt": DT, "wheelbase": L, **kw}
    z = np.zeros(1)
    with pytest.raises(ConfigError):
        step_bicycle(z, z, z, z, z, z, args["dt"], args["wheelbase"])
