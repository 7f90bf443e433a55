"""longitudinal_targets_batch: every request's end states bit for bit those of the scalar
_longitudinal_targets (as plan() computes them)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.planning.lattice import _grid, _longitudinal_targets, _setting, _start_states
from grdf.planning.targets_batch import TargetInputs, longitudinal_targets_batch
from grdf.planning.types import Decision, FollowTarget, FrenetState, LatticeParams, Surroundings

PARAMS = (
    LatticeParams(),
    LatticeParams(include_stop=False, reach_fraction=0.0, follow_gap_offsets=(0.0,)),
    LatticeParams(horizons=(3.0, 6.0), speed_offsets=(-20.0, 0.0, 30.0), reach_fraction=0.9),
)


def _request(rng: np.random.Generator, n: int, follow: bool, stop: bool
             ) -> tuple[FrenetState, Decision, Surroundings]:  # fmt: skip
    """A random ego, decision and traffic around it on 3 lanes (cars cutting in)."""
    s0 = float(rng.uniform(-20.0, 20.0))
    state = FrenetState(s0, float(rng.uniform(0.0, 35.0)), float(rng.uniform(-7.0, 3.0)),
                        float(rng.choice([0.0, 4.0, 8.0]) + rng.normal(0.0, 1.0)),
                        float(rng.normal(0.0, 0.8)), float(rng.normal(0.0, 0.5)))  # fmt: skip
    others = Surroundings(
        s0 + rng.uniform(-40.0, 120.0, n), rng.choice([0.0, 4.0, 8.0], n) + rng.normal(0.0, 1.0, n),
        rng.uniform(0.0, 35.0, n), rng.normal(0.0, 1.0, n) * (rng.random(n) < 0.5),
        rng.uniform(-8.0, 3.0, n), rng.uniform(3.0, 12.0, n), rng.uniform(1.5, 2.6, n),
    )  # fmt: skip
    lead = None
    if follow:
        lead = FollowTarget(s0 + float(rng.uniform(5.0, 60.0)), float(rng.uniform(0.0, 35.0)),
                            float(rng.uniform(-8.0, 2.0)), float(rng.uniform(5.0, 20.0)))  # fmt: skip
    decision = Decision(float(rng.choice([0.0, 4.0, 8.0])), float(rng.uniform(0.0, 35.0)), lead,
                        s0 + float(rng.uniform(0.0, 120.0)) if stop else None)  # fmt: skip
    return state, decision, others


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), which=st.integers(0, len(PARAMS) - 1),
       kinds=st.lists(st.tuples(st.integers(0, 8), st.booleans(), st.booleans()),
                      min_size=1, max_size=6))  # fmt: skip
def test_longitudinal_targets_batch_equals_scalar(seed: int, which: int,
                                                  kinds: list[tuple[int, bool, bool]]) -> None:
    rng = np.random.default_rng(seed)
    p = PARAMS[which]
    g = _grid(tuple(p.horizons), float(p.dt))
    states, decisions, settings_ = [], [], []
    for n, f, s in kinds:
        state, decision, others = _request(rng, n, f, s)
        state = _start_states(state, p)[0]
        states.append(state)
        decisions.append(decision)
        settings_.append(_setting(state, decision, others, g, p))
    widths = [q.pred[0].shape[1] for q in settings_]

    def cat(i: int) -> np.ndarray:
        return np.concatenate([q.pred[i] for q in settings_], axis=1)

    inp = TargetInputs(
        states, decisions, [q.others.x.size for q in settings_],
        np.concatenate([q.others.x for q in settings_]),
        (cat(0), cat(1), cat(2)),
        np.cumsum([0, *widths]).tolist(), [q.boxes for q in settings_],
        [q.centres for q in settings_],
    )  # fmt: skip
    got = longitudinal_targets_batch(inp, g.h_idx, p)
    for state, decision, q, ends in zip(states, decisions, settings_, got):
        want = _longitudinal_targets(state, decision, q.others, q.pred, q.boxes, g.h_idx,
                                     q.centres, p)  # fmt: skip
        for name, a, b in zip(want._fields, ends, want):
            assert a.shape == b.shape, name
            assert np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes(), name
