"""Random valid configurations never break the simulator (hypothesis).

Lanes 2-5, densities 0-60 veh/km, style mixes, platoon size 1-8 anywhere, ramp
geometry (also merge zones behind or ahead of the traffic window), ramp flows, scripted
hard brakes, rates 2-60 Hz, both driver models, capacities down to the platoon + 2,
short episodes: no exception, nothing non-finite, no live vehicle off the road or turned
beyond pi/2 (grdf.sim.fuzz).  benchmarks/fuzz.py runs the same at scale.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.sim.fuzz import check_episode, config_from_draw, describe, random_draw
from grdf.sim.scenarios import scenario_config


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_random_configurations_keep_the_invariants(seed: int) -> None:
    draw = random_draw(np.random.default_rng(seed))
    found = check_episode(config_from_draw(draw), seed)
    assert not found, f"{found} for {describe(draw)}"


@settings(max_examples=10, deadline=None)
@given(st.floats(0.0, 3000.0), st.integers(0, 1000))
def test_cut_in_with_the_platoon_anywhere(start_x: float, seed: int) -> None:
    """Issue 14's finding: a platoon far ahead of the merge zone crashed reset."""
    cfg = scenario_config("cut-in", duration=1.0)
    cfg = cfg.__class__(**{**cfg.__dict__,
                           "platoon": cfg.platoon.__class__(start_x=start_x)})
    assert not check_episode(cfg, seed)


def test_a_drawn_hard_brake_behind_a_slow_platoon_is_valid() -> None:
    """The drawn hard brake ends at most at the platoon's speed (SimConfig rejects more)."""
    draw = {**random_draw(np.random.default_rng(0)), "hard_brake": True, "platoon_speed": 1.5}
    assert config_from_draw(draw).hard_brake.final_speed_range == (0.0, 1.5)
