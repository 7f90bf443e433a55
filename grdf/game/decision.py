"""The lower layer's public interface: its result, its protocol, phases and reference vehicles.

A lower layer turns the configuration chosen by the upper layer (an index of
:mod:`grdf.game.configurations`) into a lateral decision per CAV (target lane) and the
vehicle each CAV follows (its reference), which is what
:meth:`grdf.control.platoon.ExecutionController.set_decisions` drives.

Phase (Section V): the road's physical sub-platoons (Eq. 20, :func:`detect_subplatoons` on the
leader's view) against the configuration: ``"hold"`` when they are the configuration,
``"split"`` while the road shows fewer sub-platoons than it asks for, ``"merge"`` while it shows
more; with as many but different ones, ``"split"`` when the configuration cuts a link the road
still has, else ``"merge"``.  The game uses J_sp while splitting and J_mg (with the formation
term) while merging and holding, so a realised configuration is kept together.

Reference of a CAV with target lane T: the nearest vehicle ahead in T, where the members
count by their target lanes (the nearest member ahead with target T, within
``follow_range``) and the others by their lane or indicated lane.  When that is a member,
its slot is the reference; when it is another vehicle the reference is -1 and the execution
layer's planner keeps its time gap to it (``follow_non_members=True`` makes its slot the
reference: the execution layer then follows it at the platoon's d_target = 10 m, a 0.4 s
time gap at 25 m/s, which is safe only with the CACC feed-forward members have).
``front`` records that vehicle's slot in every case.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from grdf.game.coalitions import subplatoons_of
from grdf.game.configurations import Partition, configuration_from_index
from grdf.game.prediction import references
from grdf.game.view import GameView, LeaderInbox
from grdf.sim.interface import ControlInput, check_control_input

__all__ = [
    "PHASES",
    "InboxLayer",
    "LowerDecision",
    "LowerLayer",
    "choose_references",
    "phase_of",
    "physical_partition",
]

PHASES = ("hold", "split", "merge")
ON_LANE = 1.0  # [m] beyond half a lane width a car still counts on a lane (highway-env margin)


class LowerDecision(NamedTuple):
    """Loggable result of one lower-layer decision (per-CAV arrays in platoon order)."""

    target_lane: NDArray[np.int64]  # (n,) target lane index per CAV, leader first
    reference: NDArray[np.int64]  # (n,) ControlInput slot each CAV follows (-1 = none)
    phase: str  # "hold", "split" or "merge"
    configuration: int  # the configuration index it was asked for
    # per CAV: 0 keep, 1 left, 2 right, relative to its nearest lane; for a CAV in mid lane
    # change ``continuing[i]`` is the code that continues it, the other allowed code aborts
    joint_action: tuple[int, ...]
    continuing: NDArray[np.int64]  # (n,) continue code of a CAV in mid lane change, else -1
    front: NDArray[np.int64]  # (n,) slot of the nearest vehicle ahead in the target lane (-1)
    physical: int  # configuration index the road shows (Eq. 20 on the leader's view)
    solver: str  # "enumeration", "milp" or "rules"
    flags: tuple[str, ...]  # e.g. "no_equilibrium", "missing_messages"
    joint_actions: NDArray[np.int8]  # (A, n) the feasible joint actions (rows of profits)
    profits: NDArray[np.float64]  # (A, n) J of every CAV in every row (empty for rules)
    coalition_profits: NDArray[np.float64]  # (A, C) coalition sums (Eq. 21)
    chosen: int  # row of the chosen joint action (-1 for rules)
    n_equilibria: int  # equilibria among the rows (-1: not counted)
    pruning: dict[str, int]  # what the pruning removed (grdf.game.pruning)
    terms: dict[str, NDArray[np.float64]]  # (A, n) weighted profit parts
    states: NDArray[np.float64]  # (n, 7) the members' Eq. 2 states the layer used
    state_age: NDArray[np.int64]  # (n,) [steps] their age (message delay)


class LowerLayer(Protocol):
    """A vehicle decision layer (coalition game or rules) behind one interface."""

    name: str

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """Start an episode (channel, generators)."""

    def observe(self, inp: ControlInput) -> None:
        """Send this step's LLPF messages (Eq. 2); call it every simulation step."""

    def decide(self, inp: ControlInput, configuration: int) -> LowerDecision:
        """Decide every CAV's target lane and reference for ``configuration``."""


def physical_partition(view: GameView) -> Partition:
    """The road's sub-platoons by Eq. 20 on the leader's view (members and sensed others)."""
    o = view.others
    return subplatoons_of(view.x, view.y, o.x, o.y, view.lane_width)


def phase_of(physical: Partition, wanted: Partition) -> str:
    """Phase of the reorganisation (module docstring)."""
    if physical == wanted:
        return "hold"
    if len(physical) != len(wanted):
        return "split" if len(physical) < len(wanted) else "merge"
    ends_wanted = {g[-1] for g in wanted[:-1]}
    ends_physical = {g[-1] for g in physical[:-1]}
    return "split" if ends_wanted - ends_physical else "merge"


def choose_references(
    view: GameView, lanes: NDArray[np.int64], follow_range: float, follow_non_members: bool,
    member_ref: NDArray[np.int64] | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(reference, front) slots per CAV for target ``lanes`` (n,) (module docstring).

    ``member_ref`` (n,): the nearest member ahead per CAV if the caller has it already
    (``grdf.game.prediction.references`` of these lanes), else it is computed.
    """
    n = lanes.size
    ref = references(view.x, lanes[None, :], follow_range)[0] if member_ref is None else member_ref
    o = view.others
    if o.x.size:  # nearest other vehicle ahead in (or indicating) each target lane, (n, M)
        centre = lanes[:, None] * view.lane_width
        in_lane = (np.abs(o.y[None, :] - centre) <= 0.5 * view.lane_width + ON_LANE) | (
            o.target_lane[None, :] == lanes[:, None])
        dx = o.x[None, :] - view.x[:, None]
        d = np.where(in_lane & (dx > 0.0), dx, np.inf)
        d_other = np.minimum.reduce(d, axis=1).tolist()
        other_slot = o.slot.take(d.argmin(axis=1)).tolist()
    else:
        d_other, other_slot = [math.inf] * n, [-1] * n
    x, slot = view.x.tolist(), view.slot.tolist()
    reference, front = [], []
    for i, r in enumerate(ref.tolist()):  # per CAV in scalars: the n <= 8 members
        member_first = (x[r] - x[i] if r >= 0 else math.inf) <= d_other[i]
        front.append(slot[r] if member_first and r >= 0
                     else (other_slot[i] if d_other[i] < math.inf else -1))  # fmt: skip
        reference.append((slot[r] if r >= 0 else -1) if member_first
                         else (other_slot[i] if follow_non_members else -1))  # fmt: skip
    return np.array(reference, dtype=np.int64), np.array(front, dtype=np.int64)


class InboxLayer:
    """A lower layer that decides on the leader's view (LLPF channel + sensors).

    Subclasses set ``name`` and implement :meth:`decide_view`.
    """

    name = "lower-layer"

    def __init__(self, inbox: LeaderInbox) -> None:
        self.inbox = inbox

    def reset(self, inp: ControlInput, rng: np.random.Generator) -> None:
        """New episode: a fresh LLPF channel."""
        check_control_input(inp)
        self.inbox.reset(inp, rng)

    def observe(self, inp: ControlInput) -> None:
        """Send this step's Eq. 2 messages."""
        self.inbox.send(inp)

    def decide(self, inp: ControlInput, configuration: int) -> LowerDecision:
        """Decide for ``configuration`` on what the channel and the sensors deliver
        (ConfigError naming the field of a non-finite or inconsistent ``inp``)."""
        check_control_input(inp)
        n = int(np.asarray(inp.platoon).size)
        view = self.inbox.view(inp, configuration_from_index(n, configuration))
        flags = ("missing_messages",) if np.count_nonzero(view.missing) else ()
        return self.decide_view(view, configuration, flags)

    def decide_view(self, view: GameView, configuration: int,
                    flags: tuple[str, ...]) -> LowerDecision:
        """The decision on a given view (flags about the information it rests on)."""
        raise NotImplementedError
