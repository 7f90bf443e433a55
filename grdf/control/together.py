"""Many platoon controllers' commands for one simulation step, planned and tracked together.

A batch of episodes (:class:`grdf.sim.batch.SimulatorBatch`) asks every episode's controller
for its commands once per simulation step.  A controller that drives through an
:class:`~grdf.control.platoon.ExecutionController` acts in phases: it decides (its own
period, its own state), its execution layer hands the lattice planner its requests when it
replans, adopts the plans, and tracks them.  :func:`act_together` runs the phases of all
such controllers side by side: the planner once (:func:`~grdf.control.platoon.plan_together`)
and the tracking once (:func:`~grdf.control.platoon.track_together`) for the whole batch,
bit for bit each controller's own :meth:`act` (the controllers of different episodes share
nothing).  Controllers without phases simply ``act``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from grdf.control.platoon import ExecutionController, plan_arrays, plan_together, track_together
from grdf.planning.batch import Request
from grdf.sim.interface import ControlInput, PlatoonController

Commands = tuple[np.ndarray, np.ndarray]  # acceleration [m/s^2], steering [rad] per CAV


@runtime_checkable
class PhasedController(Protocol):
    """A platoon controller whose ``act(inp)`` is ``prepare(inp)`` (its decisions), then,
    if that returned True, ``execution.act(inp)`` (else no commands)."""

    @property
    def execution(self) -> ExecutionController:
        """The execution layer that drives the CAVs."""
        ...

    def prepare(self, inp: ControlInput) -> bool:
        """Decide at ``inp``; False when there is nothing to drive (empty platoon)."""
        ...


def plan_and_take(executions: Sequence[ExecutionController], inputs: Sequence[ControlInput],
                  requests: Sequence[list[Request] | None]) -> None:
    """Plan the requests of every execution layer that replans (``requests[j]`` not None)
    in one :func:`plan_together` call and hand each its plans (``take_plans``, with its
    profiles as views of one stack)."""
    jobs = [(r, e.lattice) for e, r in zip(executions, requests) if r is not None]
    if not jobs:
        return
    planned = plan_together(jobs)
    flat = [q for plans in planned for q in plans]
    stacked = plan_arrays(flat) if flat else {}
    k = 0
    for e, inp, r in zip(executions, inputs, requests):
        if r is not None:
            n = len(r)
            e.take_plans(inp, planned.pop(0), {key: a[k : k + n] for key, a in stacked.items()})
            k += n


def drive_together(executions: Sequence[ExecutionController],
                   inputs: Sequence[ControlInput]) -> list[Commands]:
    """``executions[j].act(inputs[j])`` for every j, bit for bit, with one planner call and
    one tracking call for all of them."""
    plan_and_take(executions, inputs, [e.plan_requests(i) for e, i in zip(executions, inputs)])
    return track_together(executions, inputs)


def act_together(controllers: Sequence[PlatoonController],
                 inputs: Sequence[ControlInput]) -> list[Commands]:
    """``controllers[j].act(inputs[j])`` for every j, bit for bit: phased controllers
    (:class:`PhasedController`) decide one by one, then drive together
    (:func:`drive_together`); any other controller acts alone."""
    out: list[Commands | None] = [None] * len(controllers)
    driven: list[int] = []
    executions: list[ExecutionController] = []
    for j, (c, inp) in enumerate(zip(controllers, inputs)):
        if not isinstance(c, PhasedController):
            out[j] = c.act(inp)
        elif c.prepare(inp):
            driven.append(j)
            executions.append(c.execution)
        else:
            out[j] = (np.zeros(0), np.zeros(0))
    for j, cmd in zip(driven, drive_together(executions, [inputs[j] for j in driven])):
        out[j] = cmd
    done = [c for c in out if c is not None]
    assert len(done) == len(controllers)
    return done
