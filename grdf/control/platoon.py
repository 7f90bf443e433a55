"""The execution layer as a platoon controller (paper Section III.B).

:class:`ExecutionController` turns the decision layer's per-CAV decisions
(target lane, reference vehicle) into accelerations and steering angles:

* every ``plan_every`` simulation steps (and at once when decisions change) it
  runs the lattice planner (:mod:`grdf.planning.lattice`) for each CAV, with
  the active vehicles within ``perception_range`` as its surroundings (all CAVs
  in one :func:`grdf.planning.batch.plan_batch` call, bit for bit one ``plan``
  per CAV);
* every step, longitudinally: the LQR (:mod:`grdf.control.lqr`) follows the
  reference vehicle at d_target with the communicated acceleration fed
  forward, or, without a reference, tracks the planned speed profile; the
  command is capped by the planner's acceleration over the step (at its middle:
  the command is held for dt; plus ``planner_accel_margin``, without margin
  when the plan is an emergency stop), so a CAV brakes for any vehicle the
  planner reacts to (vehicles ahead in its current or target lane, cut-ins);
  then the actuator limits apply -- the LQR's ordinary ones, or the planner's
  emergency deceleration and jerk (``LatticeParams.emergency_decel`` /
  ``emergency_jerk``, the car's full braking) for a CAV whose plan is an
  emergency stop or whose reference vehicle brakes beyond the ordinary limit
  (so that the platoon string holds in a full stop);
* laterally: PID steering (:mod:`grdf.control.pid`) onto the planned path.

Defaults, until :meth:`ExecutionController.set_decisions` is called: each CAV
keeps its current lane and follows its platoon predecessor; the leader keeps
``default_speed`` (25 m/s).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from grdf import libm
from grdf.control.lqr import (
    LQRParams,
    apply_actuator_limits,
    follow_accel_unlimited,
    follow_gain,
    track_gain,
    track_speed_unlimited,
    update_speed_integral,
)
from grdf.control.pid import PIDParams, pid_steering
from grdf.errors import ConfigError, check_range
from grdf.planning.batch import Request, plan_batch
from grdf.planning.types import (
    Decision,
    FollowTarget,
    FrenetState,
    LatticeParams,
    PlanResult,
    Surroundings,
)
from grdf.sim.interface import ControlInput, check_control_input


@dataclass(frozen=True)
class ExecutionParams:
    """Rates, ranges and set points of the execution layer."""

    plan_every: int = 3  # [steps] replanning period (5 Hz at the 15 Hz simulation step)
    perception_range: float = 120.0  # [m] surroundings given to each CAV's planner
    d_target: float = 10.0  # [m] desired distance between rear axles (5 m bumper gap)
    default_speed: float = 25.0  # [m/s] reference speed of a CAV that follows nobody
    planner_accel_margin: float = 0.5  # [m/s^2] slack of the planner's acceleration cap
    # Replanning starts laterally from the previous plan at the current time (Werling 2010:
    # keeps consecutive plans consistent; starting from the measured lateral acceleration
    # would feed the PID's corrections back into the plan), unless the vehicle has drifted
    # from it by more than these:
    # Feed-forward of the reference vehicle's acceleration: "command" = the acceleration the
    # controller commands to a CAV reference in this very step (the CACC message carries the
    # desired acceleration; the platoon is processed front to back; zero latency), "measured"
    # = the reference's last applied acceleration from the snapshot (one step old).  HDV
    # references always use the measured one.  With "measured" the one-step delay makes the
    # constant-spacing platoon very slightly string-unstable (~1-4 % per vehicle).
    feedforward: str = "command"
    hold_speed: float = 0.5  # [m/s] below this a CAV whose plan stops is braked to a stop
    lateral_reset: float = 0.5  # [m] lateral offset from the previous plan
    lateral_speed_reset: float = 1.0  # [m/s] lateral speed difference

    def __post_init__(self) -> None:
        if not isinstance(self.plan_every, int) or self.plan_every < 1:
            raise ConfigError("plan_every", self.plan_every, "an integer >= 1")
        check_range("perception_range", self.perception_range, 0.0, None, low_open=True)
        check_range("d_target", self.d_target, 0.0, None, low_open=True)
        check_range("default_speed", self.default_speed, 0.0, None)
        check_range("planner_accel_margin", self.planner_accel_margin, 0.0, None)
        if self.feedforward not in ("command", "measured"):
            raise ConfigError("feedforward", self.feedforward, "'command' or 'measured'")
        check_range("hold_speed", self.hold_speed, 0.0, None)
        check_range("lateral_reset", self.lateral_reset, 0.0, None)
        check_range("lateral_speed_reset", self.lateral_speed_reset, 0.0, None)


def frenet_states(inp: ControlInput, idx: np.ndarray) -> np.ndarray:
    """Road-frame states (n, 6) = (s, s', s'', d, d', d'') of vehicles idx (bicycle model)."""
    psi, v, a = inp.heading[idx], inp.speed[idx], inp.accel[idx]
    yaw_rate = v * libm.tan(inp.steering[idx]) / inp.wheelbase  # psi' of the kinematic bicycle
    c, s = np.cos(psi), np.sin(psi)
    return np.stack(
        [inp.x[idx], v * c, a * c - v * s * yaw_rate, inp.y[idx], v * s, a * s + v * c * yaw_rate],
        axis=1,
    )


def surroundings(inp: ControlInput, ego: int, perception_range: float) -> Surroundings:
    """Active vehicles within perception_range of vehicle ego (excluding it)."""
    mask = inp.active & (np.abs(inp.x - inp.x[ego]) <= perception_range)
    mask[ego] = False
    i = np.flatnonzero(mask)
    c, s = np.cos(inp.heading[i]), np.sin(inp.heading[i])
    v = inp.speed[i]
    return Surroundings(
        inp.x[i], inp.y[i], v * c, v * s, inp.accel[i] * c, inp.length[i], inp.width[i],
        inp.heading[i],
    )  # fmt: skip


PLAN_PROFILES = ("s_d", "s_dd", "d", "d_d", "d_dd")  # the profiles the tracking reads


def plan_arrays(plans: Sequence[PlanResult]) -> dict[str, np.ndarray]:
    """The tracked profiles of ``plans`` stacked, (len(plans), K) each."""
    return {k: np.stack([getattr(p, k) for p in plans]) for k in PLAN_PROFILES}


def surroundings_of(inp: ControlInput, egos: np.ndarray, perception_range: float
                    ) -> list[Surroundings]:  # fmt: skip
    """:func:`surroundings` of each vehicle of ``egos``, the per-vehicle terms computed
    once for the whole road (elementwise: the same numbers)."""
    x = inp.x
    near = inp.active & (np.abs(x[None, :] - x[egos][:, None]) <= perception_range)
    near[np.arange(egos.size), egos] = False
    c, s = np.cos(inp.heading), np.sin(inp.heading)
    cols = (x, inp.y, inp.speed * c, inp.speed * s, inp.accel * c, inp.length, inp.width,
            inp.heading)  # fmt: skip
    out = []
    for row in near:
        i = row.nonzero()[0]
        out.append(Surroundings(*(a[i] for a in cols)))
    return out


def _interp(values: np.ndarray, t: np.ndarray, tau: float) -> np.ndarray:
    """Linear interpolation of rows (n, K) sampled at t (K,) at time tau (held at the ends)."""
    dt = t[1] - t[0] if t.size > 1 else 1.0
    u = min(max(tau / dt, 0.0), t.size - 1.0)
    k0 = min(int(u), t.size - 2) if t.size > 1 else 0
    w = u - k0
    if t.size == 1:
        return values[:, 0]
    return values[:, k0] * (1.0 - w) + values[:, k0 + 1] * w


class ExecutionController:
    """Lattice planning + LQR following + PID steering for every platoon CAV."""

    name = "execution"

    def __init__(
        self,
        params: ExecutionParams | None = None,
        lattice: LatticeParams | None = None,
        lqr: LQRParams | None = None,
        pid: PIDParams | None = None,
    ) -> None:
        self.params = params if params is not None else ExecutionParams()
        self.lattice = lattice if lattice is not None else LatticeParams()
        self.lqr = lqr if lqr is not None else LQRParams()
        self.pid = pid if pid is not None else PIDParams()
        # per-episode state, sized and set by reset() (-1 CAVs: not reset yet)
        self._n = -1
        self._k_follow = follow_gain(self.lqr)
        self._k_track = track_gain(self.lqr)
        self._targets: np.ndarray = np.zeros(0, dtype=int)  # [-] target lane per CAV
        self._reference: np.ndarray = np.zeros(0, dtype=int)  # [-] reference vehicle per CAV
        self._ref_speed: np.ndarray = np.zeros(0)  # [m/s] NaN = automatic
        self._pid_int: np.ndarray = np.zeros(0)  # PID integral per CAV
        self._speed_int: np.ndarray = np.zeros(0)  # speed-tracking integral per CAV
        self._plan_step = 0  # [-] simulation step of the latest plans
        self._plans: list[PlanResult] = []
        self._plan_t: np.ndarray = np.zeros(1)
        self._plan_arr: dict[str, np.ndarray] = {}
        self._emergency: np.ndarray = np.zeros(0, dtype=bool)
        self._follow_ok: np.ndarray = np.zeros(0, dtype=bool)
        self._lqr_hard = self._hard_limits()
        self._dirty = True

    def _hard_limits(self) -> LQRParams:
        """Actuator limits of full braking: the planner's emergency deceleration and jerk."""
        return replace(
            self.lqr,
            max_decel=max(self.lqr.max_decel, self.lattice.emergency_decel),
            max_jerk=max(self.lqr.max_jerk, self.lattice.emergency_jerk),
        )

    # ------------------------------------------------------------------ episode
    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """Start a new episode: default decisions, adopt the simulator's dt and geometry."""
        del rng  # the execution layer is deterministic
        plat = np.asarray(inp.platoon, dtype=int)
        n = plat.size
        self.lqr = replace(self.lqr, dt=float(inp.dt))
        self.pid = replace(self.pid, dt=float(inp.dt), wheelbase=float(inp.wheelbase))
        if n:
            self.lattice = replace(
                self.lattice,
                lane_width=float(inp.lane_width),
                lanes_count=int(inp.lanes_count),
                rear_overhang=float(inp.rear_overhang),
                ego_length=float(inp.length[plat[0]]),
                ego_width=float(inp.width[plat[0]]),
            )
        self._k_follow = follow_gain(self.lqr)
        self._k_track = track_gain(self.lqr)
        self._lqr_hard = self._hard_limits()
        self._n = n
        self._targets = np.asarray(inp.lane[plat], dtype=int).copy()
        self._reference = np.concatenate([[-1], plat[:-1]]).astype(int) if n else plat.copy()
        self._ref_speed = np.full(n, np.nan)
        if n:
            self._ref_speed[0] = self.params.default_speed
        self._pid_int = np.zeros(n)
        self._speed_int = np.zeros(n)
        self._plans = []
        self._plan_step = int(inp.step)
        self._dirty = True

    def set_decisions(
        self,
        target_lanes: npt.ArrayLike,
        reference: npt.ArrayLike,
        reference_speed: npt.ArrayLike | None = None,
    ) -> None:
        """Set per-CAV target lanes and reference vehicles (-1 = follow nothing, keep speed).

        ``reference_speed`` [m/s] (per CAV or one value; NaN = automatic) is the
        speed a CAV aims at; automatic means the reference vehicle's speed when
        following and ``default_speed`` otherwise.
        """
        lanes = np.asarray(target_lanes, dtype=int).reshape(-1)
        ref = np.asarray(reference, dtype=int).reshape(-1)
        if self._n >= 0 and (lanes.size != self._n or ref.size != self._n):
            raise ConfigError("target_lanes/reference", (lanes.size, ref.size),
                              f"{self._n} entries, one per platoon CAV")  # fmt: skip
        self._targets = lanes.copy()
        self._reference = ref.copy()
        if reference_speed is not None:
            rs = np.broadcast_to(np.asarray(reference_speed, dtype=float), lanes.shape)
            self._ref_speed = rs.copy()
        elif self._ref_speed.size != lanes.size:
            self._ref_speed = np.full(lanes.size, np.nan)
        self._dirty = True

    @property
    def plans(self) -> tuple[PlanResult, ...]:
        """The latest plan of each CAV (platoon order)."""
        return tuple(self._plans)

    # ------------------------------------------------------------------ planning
    def _decision(self, inp: ControlInput, i: int, vid: int) -> Decision:
        """The planner's decision for the i-th CAV (vehicle index vid)."""
        ref = int(self._reference[i])
        following = 0 <= ref < inp.x.size and ref != vid and bool(inp.active[ref])
        follow = None
        ref_speed = float(self._ref_speed[i])
        if following:
            c = np.cos(inp.heading[ref])
            v_ref = float(inp.speed[ref] * c)
            follow = FollowTarget(
                float(inp.x[ref]), v_ref, float(inp.accel[ref] * c), self.params.d_target
            )
            if not np.isfinite(ref_speed):
                ref_speed = v_ref
        if not np.isfinite(ref_speed):
            ref_speed = self.params.default_speed
        target_d = float(self._targets[i]) * float(inp.lane_width)
        return Decision(target_d, ref_speed, follow)

    def _replan(self, inp: ControlInput) -> None:
        """Run the lattice planner for every CAV (one :func:`plan_batch` call)."""
        self.take_plans(inp, plan_batch(self.requests(inp), self.lattice))

    def requests(self, inp: ControlInput) -> list[Request]:
        """The planner's request (start state, decision, surroundings) of every CAV at
        ``inp``: what :meth:`act` hands :func:`plan_batch` when it replans."""
        plat = np.asarray(inp.platoon, dtype=int)
        states = frenet_states(inp, plat)
        if self._plans and len(self._plans) == plat.size:
            tau = (inp.step - self._plan_step) * float(inp.dt)
            lat_prev = np.stack([_interp(self._plan_arr[k], self._plan_t, tau)
                                 for k in ("d", "d_d", "d_dd")], axis=1)  # fmt: skip
            close = (np.abs(lat_prev[:, 0] - states[:, 3]) <= self.params.lateral_reset) & (
                np.abs(lat_prev[:, 1] - states[:, 4]) <= self.params.lateral_speed_reset
            )
            states[close, 3:] = lat_prev[close]
        others = surroundings_of(inp, plat, self.params.perception_range)
        return [
            (FrenetState(*states[i].tolist()), self._decision(inp, i, vid), others[i])
            for i, vid in enumerate(plat.tolist())
        ]  # fmt: skip

    def plan_requests(self, inp: ControlInput) -> list[Request] | None:
        """Phase 1 of :meth:`act`: the requests when the CAVs replan at ``inp`` (see
        :meth:`needs_plan`), else None.  Hand their :func:`plan_batch` results to
        :meth:`take_plans`, then call :meth:`track`."""
        return self.requests(inp) if self.needs_plan(inp) else None

    def needs_plan(self, inp: ControlInput) -> bool:
        """Whether the CAVs replan at ``inp``: decisions changed, no plans yet or
        ``plan_every`` steps since the last (resets first if the platoon changed size)."""
        plat = np.asarray(inp.platoon, dtype=int)
        if plat.size == 0:
            return False
        if plat.size != self._n:
            self.reset(inp, np.random.default_rng(0))
        return (self._dirty or not self._plans
                or inp.step - self._plan_step >= self.params.plan_every)

    def take_plans(self, inp: ControlInput, plans: Sequence[PlanResult],
                   arrays: dict[str, np.ndarray] | None = None) -> None:
        """Phase 2 of :meth:`act`: adopt the plans of :meth:`plan_requests`' requests;
        ``arrays`` (optional) are their profiles already stacked (:func:`plan_arrays`)."""
        self._plans = list(plans)
        self._plan_t = self._plans[0].t
        self._plan_arr = arrays if arrays is not None else plan_arrays(self._plans)
        self._emergency = np.array([p.emergency for p in self._plans])
        self._follow_ok = np.array([p.follow_feasible for p in self._plans])
        self._plan_step = int(inp.step)
        self._dirty = False

    # ------------------------------------------------------------------ control
    @property
    def execution(self) -> ExecutionController:
        """Itself: the execution layer drives on its own decisions (a
        :class:`grdf.control.together.PhasedController` without a decision phase)."""
        return self

    def prepare(self, inp: ControlInput) -> bool:
        """No decisions of its own: always True (see :attr:`execution`)."""
        del inp
        return True

    def act(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """Acceleration [m/s^2] and steering [rad] for each platoon CAV: the phases
        :meth:`plan_requests` -> :func:`plan_batch` -> :meth:`take_plans` -> :meth:`track`
        (a vector env runs them for many controllers with one planner call); ConfigError
        naming the field of a non-finite or inconsistent ``inp`` (check_control_input)."""
        check_control_input(inp)
        if self.needs_plan(inp):
            self._replan(inp)
        return self.track(inp)

    def track(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """Phase 3 of :meth:`act`: LQR and PID commands along the current plans
        (:func:`track_together` of this controller alone)."""
        return track_together([self], [inp])[0]


def plan_together(jobs: Sequence[tuple[Sequence[Request], LatticeParams]]
                  ) -> list[list[PlanResult]]:  # fmt: skip
    """The plans of several controllers' requests, each job (its requests, its planner's
    parameters) as :func:`plan_batch` would plan it alone, bit for bit, but in one
    :func:`plan_batch` call per distinct parameter set (rows of different scenes never
    meet in it: each request is planned against its own surroundings)."""
    out: list[list[PlanResult]] = [[] for _ in jobs]
    groups: dict[LatticeParams, list[int]] = {}
    for j, (reqs, params) in enumerate(jobs):
        if reqs:
            groups.setdefault(params, []).append(j)
    for params, members in groups.items():
        plans = plan_batch([r for j in members for r in jobs[j][0]], params)
        k = 0
        for j in members:
            n = len(jobs[j][0])
            out[j], k = plans[k : k + n], k + n
    return out


def _interp_rows(values: np.ndarray, t: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Row r of ``values`` (R, K), sampled at t (K,), linearly interpolated at ``tau[r]``
    (held at the ends): :func:`_interp` per row, the same IEEE operations."""
    if t.size == 1:
        return values[:, 0]
    dt = t[1] - t[0]
    u = np.minimum(np.maximum(tau / dt, 0.0), t.size - 1.0)
    k0 = np.minimum(u.astype(np.int64), t.size - 2)
    w = u - k0
    rows = np.arange(values.shape[0])
    return values[rows, k0] * (1.0 - w) + values[rows, k0 + 1] * w


def track_together(ctrls: Sequence[ExecutionController], inputs: Sequence[ControlInput]
                   ) -> list[tuple[np.ndarray, np.ndarray]]:  # fmt: skip
    """Acceleration and steering of every controller's CAVs along its current plans
    (:meth:`ExecutionController.track` of each, bit for bit), computed in one set of
    array operations for the controllers that share platoon size, parameters and plan
    grid (every operation is elementwise per CAV, or runs front to back within a
    platoon).  Each controller must have plans (:meth:`~ExecutionController.act`, or
    :meth:`~ExecutionController.take_plans`)."""
    out: list[tuple[np.ndarray, np.ndarray]] = [(np.zeros(0), np.zeros(0)) for _ in ctrls]
    groups: dict[tuple[object, ...], list[int]] = {}
    for j, (c, inp) in enumerate(zip(ctrls, inputs)):
        n = int(np.asarray(inp.platoon).size)
        if n:
            key = (n, c.params, c.lqr, c.pid, id(c._plan_t), float(inp.dt))
            groups.setdefault(key, []).append(j)
    for members in groups.values():
        cs, ins = [ctrls[j] for j in members], [inputs[j] for j in members]
        for j, res in zip(members, _track_group(cs, ins)):
            out[j] = res
    return out


class _Tracked(NamedTuple):
    """A group's CAVs as rows (controller-major), with global vehicle indices."""

    plat: np.ndarray  # (R,) the CAV's index in the concatenated inputs
    r: np.ndarray  # (R,) its reference's (itself without one)
    valid: np.ndarray  # (R,) following a valid, active reference
    tau: np.ndarray  # [s] (R,) time since its controller's plans were made
    cat: dict[str, np.ndarray]  # the inputs' vehicle arrays, concatenated


def _gather(ctrls: Sequence[ExecutionController], inputs: Sequence[ControlInput]) -> _Tracked:
    """The rows of :func:`_track_group` (as :meth:`ExecutionController.track` indexes
    one input)."""
    n = int(np.asarray(inputs[0].platoon).size)
    sizes = np.array([inp.x.size for inp in inputs])
    off = np.repeat(np.concatenate([[0], np.cumsum(sizes)[:-1]]), n)
    plat = np.concatenate([np.asarray(inp.platoon, dtype=int) for inp in inputs])
    ref = np.concatenate([c._reference for c in ctrls])
    valid = (ref >= 0) & (ref < np.repeat(sizes, n)) & (ref != plat)
    r = np.where(valid, ref, plat) + off
    names = ("x", "y", "heading", "speed", "accel", "steering", "active")
    cat = {k: np.concatenate([getattr(inp, k) for inp in inputs]) for k in names}
    valid &= cat["active"][r]
    dt = float(inputs[0].dt)
    tau = np.array([(inp.step - c._plan_step) * dt for c, inp in zip(ctrls, inputs)])
    return _Tracked(plat + off, r, valid, np.repeat(tau, n), cat)


class _Held(NamedTuple):
    """What a group's controllers keep per CAV, concatenated (controller-major)."""

    emergency: np.ndarray  # (R,) the plan is an emergency stop
    speed_int: np.ndarray  # (R,) speed-tracking integral
    pid_int: np.ndarray  # (R,) PID integral
    follow_ok: np.ndarray  # (R,) following the reference is among the plan's candidates


def _track_group(ctrls: Sequence[ExecutionController], inputs: Sequence[ControlInput]
                 ) -> list[tuple[np.ndarray, np.ndarray]]:  # fmt: skip
    """:func:`track_together` of controllers that share platoon size, parameters and
    plan grid: the formulas of :meth:`ExecutionController.track`, row per CAV (one
    compiled loop, :mod:`grdf.control.tracking_kernel`, when numba is there; the same
    doubles as :func:`_track_numpy`)."""
    from grdf import jit

    c0, dt = ctrls[0], float(inputs[0].dt)
    g = _gather(ctrls, inputs)
    pa = {k: np.concatenate([c._plan_arr[k] for c in ctrls])
          for k in PLAN_PROFILES}  # fmt: skip
    held = _Held(*(np.concatenate([getattr(c, name) for c in ctrls])
                   for name in ("_emergency", "_speed_int", "_pid_int", "_follow_ok")))
    track = _track_compiled if jit.JIT else _track_numpy
    accel, steering, speed_int, pid_int = track(c0, dt, g, pa, held)
    n = int(np.asarray(inputs[0].platoon).size)
    out = []
    for b, c in enumerate(ctrls):
        c._speed_int, c._pid_int = speed_int[b * n : (b + 1) * n], pid_int[b * n : (b + 1) * n]
        out.append((accel[b * n : (b + 1) * n], steering[b * n : (b + 1) * n]))
    return out


def _track_compiled(c0: ExecutionController, dt: float, g: _Tracked,
                    pa: dict[str, np.ndarray], held: _Held) -> tuple[np.ndarray, ...]:
    """:func:`_track_numpy` as :func:`grdf.control.tracking_kernel.track_rows`."""
    from grdf.control.tracking_kernel import track_rows

    t = c0._plan_t
    c = _kernel_constants(c0.params, c0.lqr, c0._lqr_hard, c0.pid, dt,
                          float(t[1] - t[0]) if t.size > 1 else 1.0)
    v = g.cat
    f = {k: np.asarray(v[k], dtype=float)
         for k in ("x", "y", "heading", "speed", "accel", "steering")}  # fmt: skip
    out = track_rows((pa["s_d"], pa["s_dd"], pa["d"], pa["d_d"], pa["d_dd"]),
                     (f["x"], f["y"], f["heading"], f["speed"], f["accel"], f["steering"]),
                     g.plat.astype(np.int64), g.r.astype(np.int64),
                     (g.valid, held.emergency, held.follow_ok), g.tau,
                     held.speed_int.astype(float), held.pid_int.astype(float), c0._n, c)
    return out[0], out[1], out[2], out[3]


@functools.lru_cache(maxsize=64)
def _kernel_constants(prm: ExecutionParams, lqr: LQRParams, hard: LQRParams, pid: PIDParams,
                      dt: float, t_step: float) -> np.ndarray:
    """The constants of :func:`grdf.control.tracking_kernel.track_rows`, in its order
    (read-only)."""
    from grdf.control import tracking_kernel as tk

    k_track, k_follow = track_gain(lqr), follow_gain(lqr)
    c = np.zeros(tk.N_CONSTANTS)
    for index, value in (
        (tk.DT, dt), (tk.T_STEP, t_step), (tk.D_TARGET, prm.d_target),
        (tk.HOLD_SPEED, prm.hold_speed), (tk.MARGIN, prm.planner_accel_margin),
        (tk.MEASURED, float(prm.feedforward == "measured")),
        (tk.K_TRACK0, k_track[0]), (tk.K_TRACK1, k_track[1]),
        (tk.K_FOLLOW0, k_follow[0]), (tk.K_FOLLOW1, k_follow[1]), (tk.LQR_DT, lqr.dt),
        (tk.INT_LIMIT, lqr.int_limit), (tk.DECEL, lqr.max_decel), (tk.ACCEL, lqr.max_accel),
        (tk.JERK, lqr.max_jerk), (tk.HARD_DECEL, hard.max_decel),
        (tk.HARD_ACCEL, hard.max_accel), (tk.HARD_JERK, hard.max_jerk),
        (tk.LOOKAHEAD, pid.lookahead_time), (tk.KP, pid.kp), (tk.KI, pid.ki), (tk.KD, pid.kd),
        (tk.MAX_LAT, pid.max_lat_accel), (tk.MAX_STEER, pid.max_steer),
        (tk.STEER_RATE, pid.max_steer_rate), (tk.PID_DT, pid.dt),
        (tk.PID_INT_LIMIT, pid.int_limit), (tk.INT_BAND, pid.int_band),
        (tk.SPEED_FLOOR, pid.speed_floor), (tk.WHEELBASE, pid.wheelbase),
    ):  # fmt: skip
        c[index] = value
    c.setflags(write=False)
    return c


def _track_numpy(c0: ExecutionController, dt: float, g: _Tracked, pa: dict[str, np.ndarray],
                 held: _Held) -> tuple[np.ndarray, ...]:
    """Acceleration, wheel angle, speed-error integral and PID integral of every row."""
    prm, t, tau, v = c0.params, c0._plan_t, g.tau, g.cat
    v_plan = _interp_rows(pa["s_d"], t, tau)
    # the command holds over [tau, tau + dt]: the planned acceleration of that interval
    # is the one at its middle (at tau itself, the first step of a new plan would
    # apply the current acceleration again and react one step late)
    a_plan = _interp_rows(pa["s_dd"], t, tau + 0.5 * dt)
    # longitudinal: LQR following or speed tracking, capped by the plan
    psi, speed = v["heading"][g.plat], v["speed"][g.plat]
    vx = speed * np.cos(psi)
    c_r = np.cos(v["heading"][g.r])
    gap_err = v["x"][g.r] - v["x"][g.plat] - prm.d_target
    rel_v = v["speed"][g.r] * c_r - vx
    a_ff = v["accel"][g.r] * c_r
    v_err = v_plan - vx
    a_track = track_speed_unlimited(v_err, held.speed_int, a_plan, c0._k_track)
    # standstill hold: when the plan stops within this step, brake the remaining crawl
    # away (the tracking law alone lets the speed decay exponentially, never to 0)
    hold = (_interp_rows(pa["s_d"], t, tau + dt) <= 1e-3) & (vx < prm.hold_speed)
    a_track = np.where(hold, np.minimum(a_track, -vx / dt), a_track)
    # the plan caps the command when it is an emergency stop, when the CAV tracks it
    # (no reference), or when following the reference is not among its feasible
    # candidates (e.g. a vehicle cut in between): it then brakes for what the planner saw
    emergency = held.emergency
    capped = ~(g.valid & held.follow_ok)
    cap = np.where(emergency, a_plan, a_plan + prm.planner_accel_margin)
    cap = np.where(capped | emergency, cap, np.inf)
    accel = _longitudinal_rows(c0, g, emergency, (gap_err, rel_v, a_ff, a_track, cap))
    speed_int = np.where(g.valid, 0.0, update_speed_integral(held.speed_int, v_err,
                                                             accel != a_track, c0.lqr))
    # lateral: PID onto the planned path at the look-ahead point
    d_la = _interp_rows(pa["d"], t, tau + c0.pid.lookahead_time)
    heading_ref = libm.arctan2(_interp_rows(pa["d_d"], t, tau), np.maximum(v_plan, 0.0))
    cmd = pid_steering(
        v["y"][g.plat], psi, speed, v["accel"][g.plat], v["steering"][g.plat], d_la,
        heading_ref, _interp_rows(pa["d_dd"], t, tau), held.pid_int, c0.pid,
    )  # fmt: skip
    return accel, cmd.steering, speed_int, cmd.integral


def _longitudinal_rows(c0: ExecutionController, g: _Tracked, emergency: np.ndarray,
                       terms: tuple[np.ndarray, ...]) -> np.ndarray:  # fmt: skip
    """LQR accelerations of the rows, capped and limited; each platoon front to back for
    command feed-forward (all platoons of the group at once)."""
    gap_err, rel_v, a_ff, a_track, cap = terms
    a_prev = g.cat["accel"][g.plat]
    # a CAV whose plan is an emergency stop, or whose reference vehicle brakes beyond the
    # ordinary limit (the string must hold), may brake as hard as the car can
    hard_lim = -c0.lqr.max_decel - 1e-9
    k_follow, valid = c0._k_follow, g.valid
    if c0.params.feedforward == "measured":
        a_lqr = np.where(valid, follow_accel_unlimited(gap_err, rel_v, a_ff, k_follow), a_track)
        full = emergency | (valid & (a_ff < hard_lim))
        cmd = np.minimum(a_lqr, cap)
        return np.where(full, apply_actuator_limits(cmd, a_prev, c0._lqr_hard),
                        apply_actuator_limits(cmd, a_prev, c0.lqr))  # fmt: skip
    n = c0._n
    plat, r = g.plat.reshape(-1, n), g.r.reshape(-1, n)
    same = r[:, :, None] == plat[:, None, :]  # (B, n, n): CAV i's reference is CAV k
    pos = np.where(same.any(axis=2), same.argmax(axis=2), -1)  # (B, n)
    accel = np.zeros(plat.shape)
    rows = np.arange(plat.shape[0])
    shaped = [a.reshape(-1, n) for a in (valid, gap_err, rel_v, a_ff, a_track, cap, a_prev,
                                         emergency)]  # fmt: skip
    ok, gap, rel, aff, atr, cp, prev, emg = shaped
    for i in range(n):  # loop over the (few) CAVs, front to back
        j = pos[:, i]
        ff = np.where(ok[:, i] & (j >= 0) & (j < i), accel[rows, j], aff[:, i])
        a_i = np.where(ok[:, i], follow_accel_unlimited(gap[:, i], rel[:, i], ff, k_follow),
                       atr[:, i])  # fmt: skip
        hard = emg[:, i] | (ok[:, i] & (ff < hard_lim))
        lim_cmd = np.minimum(a_i, cp[:, i])
        accel[:, i] = np.where(hard, apply_actuator_limits(lim_cmd, prev[:, i], c0._lqr_hard),
                               apply_actuator_limits(lim_cmd, prev[:, i], c0.lqr))  # fmt: skip
    return accel.reshape(-1)
