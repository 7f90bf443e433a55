"""Closed-loop tests of the execution layer on the kinematic bicycle (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.control import (
    ExecutionController,
    ExecutionParams,
    LQRParams,
    lateral_accel,
    step_bicycle,
)
from grdf.errors import ConfigError
from grdf.sim.interface import ControlInput, PlatoonController

DT = 1.0 / 15.0
LW = 4.0
LIM = LQRParams()


class World:
    """CAVs driven by the controller; other vehicles at constant speed (given accel 0)."""

    def __init__(self, x: list[float], y: list[float], v: list[float], n_cav: int) -> None:
        n = len(x)
        self.x, self.y, self.v = (np.array(a, dtype=float) for a in (x, y, v))
        self.psi, self.a, self.delta = np.zeros(n), np.zeros(n), np.zeros(n)
        self.platoon = np.arange(n_cav)
        self.step = 0

    def inp(self) -> ControlInput:
        """The controller's snapshot."""
        n = self.x.size
        lane = np.clip(np.rint(self.y / LW), 0, 2).astype(int)
        return ControlInput(
            time=self.step * DT, step=self.step, dt=DT, x=self.x.copy(), y=self.y.copy(),
            heading=self.psi.copy(), speed=self.v.copy(), accel=self.a.copy(),
            steering=self.delta.copy(), length=np.full(n, 5.0), width=np.full(n, 2.0),
            lane=lane, target_lane=lane, active=np.ones(n, bool), crashed=np.zeros(n, bool),
            platoon=self.platoon, lanes_count=3, lane_width=LW, rear_overhang=1.0, wheelbase=3.0,
        )

    def advance(self, a: np.ndarray, delta: np.ndarray) -> None:
        """Apply the commands and step everyone with the bicycle model."""
        self.a[self.platoon], self.delta[self.platoon] = a, delta
        self.x, self.y, self.psi, self.v = step_bicycle(
            self.x, self.y, self.psi, self.v, self.a, self.delta, DT, 3.0
        )
        self.step += 1


def run(world: World, ctrl: ExecutionController, seconds: float, hook=None) -> dict:
    """Closed loop; returns histories (steps, vehicles)."""
    ctrl.reset(world.inp(), np.random.default_rng(0))
    hist: dict[str, list] = {k: [] for k in ("x", "y", "psi", "v", "a", "delta")}
    for k in range(int(round(seconds / DT))):
        if hook is not None:
            hook(k, ctrl)
        a, d = ctrl.act(world.inp())
        assert np.all(np.isfinite(a)) and np.all(np.isfinite(d))
        world.advance(a, d)
        for key in hist:
            hist[key].append(getattr(world, key).copy())
    return {k: np.array(v) for k, v in hist.items()}


def _assert_actuator_limits(h: dict, cav: np.ndarray) -> None:
    a = h["a"][:, cav]
    assert a.max() <= LIM.max_accel + 1e-9 and a.min() >= -LIM.max_decel - 1e-9
    jerk = np.diff(np.vstack([np.zeros((1, cav.size)), a]), axis=0) / DT
    assert np.abs(jerk).max() <= LIM.max_jerk * (1 + 1e-6)


def _corners(x: float, y: float, p: float) -> np.ndarray:
    """Corners (4, 2) of a 5 m x 2 m body whose rear axle is 1 m from its rear."""
    loc = np.array([[-1.0, -1.0], [-1.0, 1.0], [4.0, 1.0], [4.0, -1.0]])
    c, s = np.cos(p), np.sin(p)
    return np.stack([x + loc[:, 0] * c - loc[:, 1] * s, y + loc[:, 0] * s + loc[:, 1] * c], 1)


def _overlap(x1: float, y1: float, p1: float, x2: float, y2: float, p2: float) -> bool:
    """Two oriented bodies overlap (separating-axis test)."""
    a, b = _corners(x1, y1, p1), _corners(x2, y2, p2)
    for p in (p1, p2):
        for ax in (np.array([np.cos(p), np.sin(p)]), np.array([-np.sin(p), np.cos(p)])):
            pa, pb = a @ ax, b @ ax
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def test_is_a_platoon_controller() -> None:
    c: PlatoonController = ExecutionController()  # structural typing, checked by mypy
    assert c.name == "execution"
    w = World([0.0], [4.0], [25.0], 1)
    c.reset(w.inp(), np.random.default_rng(0))
    a, d = c.act(w.inp())
    assert a.shape == (1,) and d.shape == (1,)


def test_lane_change_on_empty_road() -> None:
    w = World([0.0], [4.0], [25.0], 1)
    c = ExecutionController()
    h = run(w, c, 8.0, lambda k, ctrl: ctrl.set_decisions([2], [-1]) if k == 0 else None)
    y, psi = h["y"][:, 0], h["psi"][:, 0]
    k6 = int(round(6.0 / DT))
    assert abs(y[k6 - 1] - 8.0) < 0.1 and abs(psi[k6 - 1]) < 0.02
    assert np.all(np.abs(y[k6:] - 8.0) < 0.1)
    assert y.max() - 8.0 < 0.3  # overshoot
    lat = lateral_accel(h["v"][:, 0], h["delta"][:, 0])
    assert np.abs(lat).max() <= c.lattice.max_lat_accel + 1e-6
    # finite-difference lateral acceleration of the executed path agrees
    vy = np.diff(y) / DT
    assert np.abs(np.diff(vy) / DT).max() <= c.lattice.max_lat_accel + 0.2
    _assert_actuator_limits(h, np.array([0]))
    assert abs(h["v"][-1, 0] - 25.0) < 0.3


@pytest.mark.parametrize("feedforward", ["command", "measured"])
def test_platoon_speed_step_is_string_stable(feedforward: str) -> None:
    n = 5
    w = World([-10.0 * i for i in range(n)], [4.0] * n, [25.0] * n, n)
    c = ExecutionController(params=ExecutionParams(feedforward=feedforward))

    def hook(k: int, ctrl: ExecutionController) -> None:
        if k == 15:  # at 1 s the leader's reference speed steps down by 5 m/s
            ctrl.set_decisions([1] * n, [-1, 0, 1, 2, 3], [20.0] + [np.nan] * (n - 1))

    h = run(w, c, 20.0, hook)
    e = h["x"][:, :-1] - h["x"][:, 1:] - 10.0  # spacing errors of cars 1..4
    assert abs(h["v"][-1, 0] - 20.0) < 0.05
    k15 = int(round(16.0 / DT))  # 15 s after the step
    assert np.all(np.abs(e[k15:]) < 0.5)
    peak = np.abs(e).max(axis=0)
    if feedforward == "command":
        assert np.all(np.diff(peak) <= 1e-9)  # strictly no growth along the string
    else:
        assert np.all(peak[1:] <= peak[:-1] * 1.05 + 1e-3)  # one-step delay: <5 % per car
    assert peak.max() < 0.5
    _assert_actuator_limits(h, np.arange(n))


def _obstacle_world(blocked: bool) -> World:
    xs, ys, vs = [0.0, 100.0], [4.0, 4.0], [25.0, 0.0]
    if blocked:  # a wall of stopped vehicles in both other lanes alongside
        for lane in (0, 2):
            for x in np.arange(30.0, 160.0, 8.0):
                xs.append(float(x))
                ys.append(lane * LW)
                vs.append(0.0)
    return World(xs, ys, vs, 1)


@pytest.mark.parametrize("blocked", [False, True])
def test_stopped_obstacle_ahead(blocked: bool) -> None:
    w = _obstacle_world(blocked)
    c = ExecutionController()
    h = run(w, c, 15.0, lambda k, ctrl: ctrl.set_decisions([0], [-1]) if k == 0 else None)
    x, y, psi = h["x"][:, 0], h["y"][:, 0], h["psi"][:, 0]
    for k in range(0, x.size, 2):  # no overlap with any other vehicle, ever
        for j in range(1, w.x.size):
            assert not _overlap(x[k], y[k], psi[k], h["x"][k, j], h["y"][k, j], 0.0)
    if blocked:
        assert abs(y[-1] - 4.0) < 0.1 and h["v"][-1, 0] < 0.05
        assert 95.0 < x[-1] + 4.0 < 99.0  # front bumper stopped behind the rear (99 m)
    else:
        assert x[-1] > 120.0 and abs(y[-1]) < 0.1 and h["v"][-1, 0] > 24.0
    _assert_actuator_limits(h, np.array([0]))


def test_set_decisions_validates_length() -> None:
    w = World([0.0, -10.0], [4.0, 4.0], [25.0, 25.0], 2)
    c = ExecutionController()
    c.reset(w.inp(), np.random.default_rng(0))
    with pytest.raises(ConfigError):
        c.set_decisions([1], [-1])
    with pytest.raises(ConfigError):
        ExecutionParams(plan_every=0)


@pytest.mark.parametrize("field, slot", [("x", 0), ("y", 0), ("speed", 2), ("heading", 1)])
def test_a_non_finite_input_is_refused_naming_the_field(field: str, slot: int) -> None:
    # slot 0 is the HDV ahead: its NaN x used to drop it from the surroundings silently
    import dataclasses

    from grdf.game.scene import Car, make_scene

    inp = make_scene([Car(100.0, 1), Car(90.0, 1), Car(80.0, 1)],
                     [Car(96.0, 2, 24.0, target_lane=1, vy=-1.2)])
    values = getattr(inp, field).copy()
    values[slot] = np.nan
    controller = ExecutionController()
    controller.reset(inp, np.random.default_rng(0))
    with pytest.raises(ConfigError) as err:
        controller.act(dataclasses.replace(inp, **{field: values}))
    assert err.value.field == f"inp.{field}"
