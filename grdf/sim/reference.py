"""Built-in reference controller: keep the lane and follow (method ``reference``).

The evaluation's ``keep-lane`` method is the same behaviour driven through the
execution layer (:mod:`grdf.control.platoon`); this one needs nothing but the simulator.

- Lateral: highway-env's steering cascade onto the CAV's own lane centre.
- Leader: ACC with IDM on the nearest vehicle ahead in its lane (CAV constants below).
- Followers: CACC at ``spacing`` between rear axles on their platoon predecessor, with
  the predecessor's communicated acceleration as feed-forward,
  a = a_pred + k_p (x_pred - x - d) + k_d (v_pred - v);
  when the radar target (nearest vehicle ahead in the lane) is not the predecessor,
  e.g. after a cut-in, they take the smaller of that and IDM on the radar target.
No lane changes ever.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grdf.errors import check_range
from grdf.sim.drivers import steering_cascade
from grdf.sim.idm import IDMParams, idm_acceleration
from grdf.sim.interface import ControlInput
from grdf.sim.neighbours import on_lane


@dataclass(frozen=True)
class ReferenceParams:
    """Gains and constants of the reference (keep-lane) controller."""

    spacing: float = 10.0  # [m] d_target between rear axles
    kp: float = 0.6  # [1/s^2] CACC spacing gain
    kd: float = 1.4  # [1/s] CACC relative-speed gain
    acc_time_headway: float = 1.0  # [s] ACC/IDM T of the leader and on foreign targets
    acc_jam_distance: float = 2.0  # [m] ACC/IDM s0
    acc_comfort_acc: float = 3.0  # [m/s^2] IDM a
    acc_comfort_dec: float = 5.0  # [m/s^2] IDM b
    reference_speed: float = 25.0  # [m/s] leader's cruise speed

    def __post_init__(self) -> None:
        check_range("spacing", self.spacing, 0.0, 100.0, low_open=True)
        check_range("kp", self.kp, 0.0, 10.0)
        check_range("kd", self.kd, 0.0, 10.0)
        check_range("acc_time_headway", self.acc_time_headway, 0.0, 5.0, low_open=True)
        check_range("reference_speed", self.reference_speed, 0.0, 45.0)


def radar_targets(inp: ControlInput, lanes: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Nearest active vehicle ahead of each ``idx`` in the given lane (-1 if none).

    A vehicle counts in a lane when its reference point is within lane_width/2 + 1 m of
    the lane centre (as the simulator's neighbour rule).  Vectorised over (idx, vehicles).
    """
    yc = lanes * inp.lane_width
    in_lane = inp.active[None, :] & on_lane(inp.y[None, :], yc[:, None], inp.lane_width)
    dx = inp.x[None, :] - inp.x[idx][:, None]
    ahead = in_lane & (dx > 0)
    ahead[np.arange(idx.size), idx] = False
    d = np.where(ahead, dx, np.inf)
    j = np.argmin(d, axis=1)
    return np.where(np.isfinite(d[np.arange(idx.size), j]), j, -1)


class ReferenceController:
    """Keep lane, follow: the platoon's behaviour with no reorganisation."""

    name = "reference"

    def __init__(self, params: ReferenceParams | None = None) -> None:
        self.params = params or ReferenceParams()
        self.lanes = np.zeros(0, dtype=np.int64)

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """Remember each CAV's start lane."""
        self.lanes = inp.lane[inp.platoon].copy()

    def _idm(self, inp: ControlInput, ego: np.ndarray, target: np.ndarray) -> np.ndarray:
        p = self.params
        n = ego.size
        params = IDMParams(np.full(n, p.acc_comfort_acc), np.full(n, -p.acc_comfort_dec),
                           np.full(n, p.acc_jam_distance), np.full(n, p.acc_time_headway),
                           np.full(n, 4.0))
        t = np.maximum(target, 0)
        dv = inp.speed[ego] - inp.speed[t] * np.cos(inp.heading[t] - inp.heading[ego])
        # bumper gap between rear axles of bodies with the platoon's rear overhang
        gap = inp.x[t] - inp.x[ego] - inp.length[ego]
        return idm_acceleration(inp.speed[ego], np.full(n, p.reference_speed), gap, dv,
                                target >= 0, params)

    def act(self, inp: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """CACC/ACC accelerations and lane-keeping steering for the platoon."""
        p = self.params
        pl = inp.platoon
        radar = radar_targets(inp, self.lanes, pl)
        acc = self._idm(inp, pl, radar)
        if pl.size > 1:
            f, pred = pl[1:], pl[:-1]
            cacc = (inp.accel[pred] + p.kp * (inp.x[pred] - inp.x[f] - p.spacing)
                    + p.kd * (inp.speed[pred] - inp.speed[f]))
            foreign = radar[1:] != pred
            acc[1:] = np.where(foreign, np.minimum(cacc, acc[1:]), cacc)
        steer = steering_cascade(inp.y[pl], inp.heading[pl], inp.speed[pl],
                                 self.lanes * inp.lane_width, np.full(pl.size, inp.wheelbase),
                                 dt=inp.dt)
        return acc, steer
