"""The lower layer reads the members through the LLPF channel: delay, noise, relays."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from grdf.game import RuleParams, make_lower_layer
from grdf.game.communication import ChannelParams
from grdf.game.lower_layer import game_params_for
from grdf.game.scene import Car, make_scene
from grdf.game.view import eq2_states
from grdf.sim.config import SimConfig

CFG = SimConfig()
DT = 1.0 / 15.0


def scene_at(step: int):
    """The platoon in one lane at 25 m/s (member 2 at 20 m/s), at simulation step ``step``."""
    t = step * DT
    return make_scene([Car(100.0 + 25.0 * t, 1), Car(90.0 + 25.0 * t, 1),
                       Car(80.0 + 20.0 * t, 1, 20.0)], [Car(300.0 + 25.0 * t, 0)],
                      step=step, time=t)


@pytest.mark.parametrize("kind", ["grdf", "rrl"])
@pytest.mark.parametrize("delay", [0, 1, 4])
@pytest.mark.parametrize("configuration", [0, 1])  # (0,1,2); (0)(1,2): 2 relayed by 1
def test_decisions_see_member_states_delay_steps_old(kind: str, delay: int,
                                                      configuration: int) -> None:
    channel = ChannelParams(delay_steps=delay)
    params = (replace(game_params_for(CFG), channel=channel) if kind == "grdf"
              else replace(RuleParams.for_config(CFG), channel=channel))
    layer = make_lower_layer(kind, CFG, params)
    layer.reset(scene_at(0), np.random.default_rng(0))
    steps = 6
    for s in range(steps + 1):
        inp = scene_at(s)
        layer.observe(inp)
        d = layer.decide(inp, configuration)
        seen = d.states[:, 1]  # x of every member as the decision saw it
        now = inp.x[inp.platoon]
        if s < delay:  # nothing has arrived yet: the leader's sensors stand in, flagged
            assert "missing_messages" in d.flags and np.allclose(seen, now)
            continue
        old = scene_at(s - delay)
        assert seen[0] == pytest.approx(now[0])  # the leader knows itself
        assert np.allclose(seen[1:], old.x[old.platoon][1:])
        assert d.state_age.tolist() == [0, delay, delay]
        assert "missing_messages" not in d.flags


def test_message_noise_reaches_the_decision_and_is_seeded() -> None:
    noisy = replace(game_params_for(CFG),
                    channel=ChannelParams(noise_std=(0.0, 0.5, 0.1, 0.2, 0.0, 0.0, 0.0)))
    seen = []
    for seed in (3, 3, 4):
        layer = make_lower_layer("grdf", CFG, noisy)
        inp = scene_at(0)
        layer.reset(inp, np.random.default_rng(seed))
        layer.observe(inp)
        seen.append(layer.decide(inp, 0).states)
    truth = make_lower_layer("grdf", CFG)
    truth.reset(scene_at(0), np.random.default_rng(0))
    truth.observe(scene_at(0))
    exact = truth.decide(scene_at(0), 0).states
    assert np.array_equal(seen[0], seen[1]) and not np.array_equal(seen[0], seen[2])
    err = seen[0] - exact
    assert np.all(err[0] == 0.0)  # the leader's own state carries no message noise
    assert np.all(err[1:, 1] != 0.0) and np.all(err[1:, 0] == 0.0)  # x noisy, lane exact


def test_eq2_states_are_the_kinematic_bicycle_messages_bit_for_bit() -> None:
    # the Eq. 2 message of every member against its products written out in full, on random
    # headings, steering angles, speeds and accelerations (signed zeros included)
    inp = make_scene([Car(100.0 - 10.0 * i, 1) for i in range(8)], [Car(300.0, 0)])
    idx = np.asarray(inp.platoon, dtype=np.int64)
    rng = np.random.default_rng(3)
    for _ in range(40):
        inp.heading[idx] = rng.normal(0.0, 0.05, 8) * (rng.random(8) < 0.8)
        inp.heading[idx[0]] = -0.0
        inp.steering[idx] = rng.normal(0.0, 0.02, 8)
        inp.speed[idx] = rng.uniform(0.0, 35.0, 8)
        inp.accel[idx] = rng.normal(0.0, 2.0, 8)
        h, v, a = inp.heading[idx], inp.speed[idx], inp.accel[idx]
        yaw_rate = v * np.tan(inp.steering[idx]) / inp.wheelbase
        c, s = np.cos(h), np.sin(h)
        want = np.array([inp.target_lane[idx], inp.x[idx], inp.y[idx], v * c, v * s,
                         a * c - v * s * yaw_rate, a * s + v * c * yaw_rate], dtype=np.float64).T
        got = eq2_states(inp, idx)
        assert got.shape == want.shape and got.tobytes() == want.tobytes()
