"""What the platoon's decision layer knows: members through LLPF, other vehicles through sensors.

Members (SPEC "Communication (LLPF)"): every CAV broadcasts its Eq. 2 message
(target lane, x, y, vx, vy, ax, ay) each simulation step over a
:class:`~grdf.game.communication.CommunicationChannel`, which adds the configured Gaussian
noise and delay.  The game is solved by the platoon leader (vehicle 0; the decision is
centralised as in the upper layer), which knows its own state exactly.  A member the leader
hears directly (a sub-platoon leader, or a follower of the leader's own sub-platoon) is read
from the leader's inbox; any other member (a follower of another sub-platoon) from the first
vehicle that hears it (its sub-leader or predecessor), which relays it to the leader.  The
relay adds no further delay or noise (a simplification; the message keeps the delay and
noise of its own link).  A member from whom nothing has arrived yet (the first ``delay``
steps of an episode, or a caller that never sent) is taken from the leader's sensors
instead and marked ``missing``.

Other vehicles: active non-platoon vehicles from ``perception_behind`` behind the last
member to ``perception_ahead`` ahead of the leader, with optional Gaussian sensor noise on
x, y, vx, vy; their indicators (target lanes) are observed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from grdf import libm
from grdf.errors import ConfigError, check_range
from grdf.game.communication import (
    N_FIELDS,
    ChannelParams,
    CommunicationChannel,
    llpf_adjacency,
)
from grdf.game.configurations import Partition
from grdf.sim.interface import ControlInput

__all__ = [
    "GameView",
    "LeaderInbox",
    "Others",
    "SensingParams",
    "build_view",
    "eq2_states",
]

F_TARGET, F_X, F_Y, F_VX, F_VY, F_AX, F_AY = range(N_FIELDS)


@dataclass(frozen=True)
class SensingParams:
    """Range and noise of the leader's view of the other vehicles."""

    # [m] ahead of the leader: the prediction horizon (3 s) at 40 m/s closing plus the
    # planner's 120 m perception range would both fit; 150 m covers a stopped car at 25 m/s
    # well beyond the horizon
    perception_ahead: float = 150.0
    perception_behind: float = 60.0  # [m] behind the last member: 3 s at 20 m/s faster
    # [m, m, m/s, m/s] Gaussian noise std of sensed x, y, vx, vy; default exact sensors (the
    # channel carries the members' noise; set both to study robustness)
    noise_std: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        check_range("perception_ahead", self.perception_ahead, 0.0, 1000.0)
        check_range("perception_behind", self.perception_behind, 0.0, 1000.0)
        if len(self.noise_std) != 4:
            raise ConfigError("noise_std", self.noise_std, "4 values (x, y, vx, vy)")
        for name, s in zip(("x", "y", "vx", "vy"), self.noise_std, strict=True):
            check_range(f"noise_std[{name}]", float(s), 0.0, 100.0)


class Others(NamedTuple):
    """Sensed non-platoon vehicles as (M,) arrays."""

    x: NDArray[np.float64]  # [m] rear axle
    y: NDArray[np.float64]  # [m]
    vx: NDArray[np.float64]  # [m/s]
    vy: NDArray[np.float64]  # [m/s]
    ax: NDArray[np.float64]  # [m/s^2] along the road
    target_lane: NDArray[np.int64]  # [-] indicated lane
    length: NDArray[np.float64]  # [m]
    width: NDArray[np.float64]  # [m]
    slot: NDArray[np.int64]  # ControlInput slot


class GameView(NamedTuple):
    """The decision layer's picture of the road at one step."""

    step: int  # [-] simulation step of the snapshot
    states: NDArray[np.float64]  # (n, 7) members' Eq. 2 states (MESSAGE_FIELDS order)
    age: NDArray[np.int64]  # (n,) [steps] age of each member's state (0 = the leader's own)
    missing: NDArray[np.bool_]  # (n,) no message arrived: the leader's sensors stood in
    slot: NDArray[np.int64]  # (n,) ControlInput slots of the members
    others: Others
    lanes_count: int
    lane_width: float  # [m]
    length: float  # [m] members' body length
    width: float  # [m] members' body width
    rear_overhang: float  # [m]

    @property
    def x(self) -> NDArray[np.float64]:
        """(n,) members' x [m]."""
        return self.states[:, F_X]

    @property
    def y(self) -> NDArray[np.float64]:
        """(n,) members' y [m]."""
        return self.states[:, F_Y]

    @property
    def vx(self) -> NDArray[np.float64]:
        """(n,) members' longitudinal speed [m/s]."""
        return self.states[:, F_VX]

    @property
    def vy(self) -> NDArray[np.float64]:
        """(n,) members' lateral speed [m/s]."""
        return self.states[:, F_VY]

    @property
    def target_lane(self) -> NDArray[np.int64]:
        """(n,) members' communicated target lanes."""
        return np.rint(self.states[:, F_TARGET]).astype(np.int64)


def eq2_states(inp: ControlInput, idx: NDArray[np.int64]) -> NDArray[np.float64]:
    """(n, 7) Eq. 2 messages (target lane, x, y, vx, vy, ax, ay) of vehicles ``idx`` (one
    compiled loop, :func:`grdf.game.view_kernel.eq2_loop`, when numba is there: the same
    doubles as :func:`eq2_states_numpy`)."""
    from grdf import jit

    idx = np.asarray(idx)
    if not (jit.JIT and idx.ndim == 1):
        return eq2_states_numpy(inp, idx)
    from grdf.game.view_kernel import eq2_loop

    f = [np.asarray(getattr(inp, k), dtype=np.float64)
         for k in ("x", "y", "heading", "speed", "accel", "steering")]  # fmt: skip
    return eq2_loop(idx.astype(np.int64, copy=False), np.asarray(inp.target_lane),
                    (f[0], f[1], f[2], f[3], f[4], f[5]), float(inp.wheelbase))


def eq2_states_numpy(inp: ControlInput, idx: NDArray[np.int64]) -> NDArray[np.float64]:
    """:func:`eq2_states` in NumPy steps (its reference)."""
    h, v, a = inp.heading[idx], inp.speed[idx], inp.accel[idx]
    yaw_rate = v * libm.tan(inp.steering[idx]) / inp.wheelbase  # kinematic bicycle
    c, s = np.cos(h), np.sin(h)
    vc, vs = v * c, v * s  # (v s yaw_rate is (v s) yaw_rate: the same products)
    return np.array([inp.target_lane[idx], inp.x[idx], inp.y[idx], vc, vs,
                     a * c - vs * yaw_rate, a * s + vc * yaw_rate], dtype=np.float64).T


def _read_members(
    inp: ControlInput, messages: NDArray[np.float64], delay: int
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_]]:
    """Members' states from the ``[receiver, sender, field]`` inbox (module docstring)."""
    plat = np.asarray(inp.platoon, dtype=np.int64)
    n = plat.size
    if messages.shape != (n, n, N_FIELDS):
        raise ConfigError("messages", messages.shape, f"shape ({n}, {n}, {N_FIELDS})")
    heard = np.logical_and.reduce(np.isfinite(messages), axis=2)  # [receiver, sender]
    first = np.argmax(heard, axis=0)  # receiver 0 first, else the lowest relaying index
    flat = first * n + np.arange(n)  # [first[j], j] in the (n, n) inbox, gathered by take
    got: NDArray[np.bool_] = heard.reshape(-1).take(flat)
    states: NDArray[np.float64] = messages.reshape(n * n, N_FIELDS).take(flat, axis=0)
    own = eq2_states(inp, plat)
    missing: NDArray[np.bool_] = np.logical_not(got)
    missing[0] = False
    if np.count_nonzero(missing):
        states[missing] = own[missing]
    states[0] = own[0]  # the leader knows itself
    age = np.where(got, delay, 0).astype(np.int64)
    age[0] = 0
    return states, age, missing


def _sense_others(
    inp: ControlInput, params: SensingParams, rng: np.random.Generator | None
) -> Others:
    """Non-platoon vehicles in the perception window, with sensor noise."""
    plat = np.asarray(inp.platoon, dtype=np.int64)
    x_front = float(np.maximum.reduce(inp.x[plat])) + params.perception_ahead
    x_back = float(np.minimum.reduce(inp.x[plat])) - params.perception_behind
    mask = inp.active & (inp.x >= x_back) & (inp.x <= x_front)
    mask[plat] = False
    i = mask.nonzero()[0]
    h = inp.heading[i]
    cos_h, speed = np.cos(h), inp.speed[i]
    cols = np.array([inp.x[i], inp.y[i], speed * cos_h, speed * np.sin(h)])
    if rng is not None and i.size and any(s > 0.0 for s in params.noise_std):
        std = np.asarray(params.noise_std, dtype=np.float64)
        cols = cols + rng.standard_normal(cols.shape) * std[:, None]
    # (the gathers are fresh arrays: no copies for the dtype)
    return Others(cols[0], cols[1], cols[2], cols[3], inp.accel[i] * cos_h,
                  np.asarray(inp.target_lane[i], dtype=np.int64),
                  np.asarray(inp.length[i], dtype=np.float64),
                  np.asarray(inp.width[i], dtype=np.float64), i)  # fmt: skip


def build_view(
    inp: ControlInput,
    messages: NDArray[np.float64],
    delay: int,
    sensing: SensingParams,
    rng: np.random.Generator | None = None,
) -> GameView:
    """The leader's view: members from the LLPF inbox ``messages`` (n, n, 7), others sensed."""
    plat = np.asarray(inp.platoon, dtype=np.int64)
    if plat.size == 0:
        raise ConfigError("platoon", 0, "at least one platoon vehicle")
    states, age, missing = _read_members(inp, np.asarray(messages, dtype=np.float64), delay)
    lead = int(plat[0])
    return GameView(int(inp.step), states, age, missing, plat, _sense_others(inp, sensing, rng),
                    int(inp.lanes_count), float(inp.lane_width), float(inp.length[lead]),
                    float(inp.width[lead]), float(inp.rear_overhang))  # fmt: skip


class LeaderInbox:
    """The LLPF channel of an episode and the leader's sensors, as the lower layers use them."""

    def __init__(self, channel: ChannelParams, sensing: SensingParams,
                 bidirectional_followers: bool = True) -> None:
        """``bidirectional_followers``: the paper's two-way leader/follower links (module doc)."""
        self.channel_params = channel
        self.sensing = sensing
        self.bidirectional = bool(bidirectional_followers)
        self.channel: CommunicationChannel | None = None
        self._rng: np.random.Generator | None = None
        self._partition: Partition = ()

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """New episode: a fresh channel (message noise from ``rng``) for the platoon."""
        n = int(np.asarray(inp.platoon).size)
        if n == 0:
            raise ConfigError("platoon", 0, "at least one platoon vehicle")
        seeds = rng.integers(0, 2**63 - 1, size=2)
        channel_rng = np.random.default_rng(int(seeds[0]))
        self._rng = np.random.default_rng(int(seeds[1]))
        adj = llpf_adjacency([tuple(range(n))], self.bidirectional)
        self.channel = CommunicationChannel(n, channel_rng, self.channel_params, adj)
        self._partition = (tuple(range(n)),)

    def _channel(self) -> CommunicationChannel:
        if self.channel is None:
            raise RuntimeError("LeaderInbox.reset(inp, rng) must be called first")
        return self.channel

    def send(self, inp: ControlInput) -> None:
        """Every member broadcasts its Eq. 2 state of this step."""
        self._channel().send(int(inp.step), eq2_states(inp, np.asarray(inp.platoon, np.int64)))

    def view(self, inp: ControlInput, partition: Partition) -> GameView:
        """The leader's view now; links of ``partition`` apply to messages sent from now on."""
        ch = self._channel()
        if partition != self._partition:
            ch.set_configuration(partition, self.bidirectional)
            self._partition = tuple(tuple(g) for g in partition)
        return build_view(inp, ch.receive(int(inp.step)), ch.params.delay_steps, self.sensing,
                          self._rng)
