"""grdf.config_dict: configurations back from their saved JSON, and envs made from dicts."""

from __future__ import annotations

import dataclasses
import json

import gymnasium
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.config_dict import config_of, from_mapping
from grdf.errors import ConfigError
from grdf.rl import REORG_ENV_ID, ReorgEnvConfig
from grdf.rl.observation import ObservationParams
from grdf.rl.reorg_env import PlatoonReorgEnv, PlatoonReorgVectorEnv
from grdf.rl.reorg_reward import ReorgRewardParams
from grdf.sim.config import SimConfig
from grdf.sim.fuzz import config_from_draw, random_draw
from grdf.sim.scenarios import SCENARIOS, scenario_config


def _through_json(config: object) -> dict:
    """What a result directory keeps of ``config``: its asdict as JSON, read back."""
    return json.loads(json.dumps(dataclasses.asdict(config)))  # type: ignore[call-overload]


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_a_scenarios_saved_configuration_reads_back_equal(scenario: str) -> None:
    cfg = scenario_config(scenario, duration=12.5)
    data = json.loads(cfg.to_json())
    assert from_mapping(SimConfig, data) == cfg  # the styles' tuples came back from lists


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_random_valid_configurations_read_back_equal(seed: int) -> None:
    cfg = config_from_draw(random_draw(np.random.default_rng(seed)))
    assert from_mapping(SimConfig, _through_json(cfg)) == cfg


def test_an_env_configuration_with_a_nested_simulator_reads_back_equal() -> None:
    cfg = ReorgEnvConfig(scenario="hard-brake", lower="rrl", decide_every=2,
                         observation=ObservationParams(k_nearest=4, speed_noise=0.3),
                         sim=scenario_config("hard-brake", duration=7.0))
    assert from_mapping(ReorgEnvConfig, _through_json(cfg)) == cfg


def test_a_partial_dict_changes_only_the_fields_it_names() -> None:
    got = from_mapping(ReorgEnvConfig, {"scenario": "hard-brake",
                                        "observation": {"k_nearest": 4},
                                        "reorg": {"tau_min": 3.0}})
    want = ReorgEnvConfig(scenario="hard-brake", observation=ObservationParams(k_nearest=4),
                          reorg=ReorgRewardParams(tau_min=3.0))
    assert got == want
    assert got.reward == ReorgEnvConfig().reward and got.decision_period == 6


def test_with_a_base_the_fields_left_out_are_the_bases_nested_ones_too() -> None:
    base = scenario_config("cut-in")
    got = from_mapping(SimConfig, {"frequency": 10.0, "traffic": {"spawn_gap": 20.0}}, base=base)
    assert got == dataclasses.replace(base, frequency=10.0,
                                      traffic=dataclasses.replace(base.traffic, spawn_gap=20.0))
    assert got.traffic.lanes == base.traffic.lanes and got.road == base.road


def test_an_envs_sim_dict_changes_its_scenarios_simulator_not_the_defaults() -> None:
    env = gymnasium.make(REORG_ENV_ID, config={"scenario": "hard-brake", "duration": 6.0,
                                               "sim": {"frequency": 10.0}})
    assert isinstance(env.unwrapped, PlatoonReorgEnv)
    want = dataclasses.replace(scenario_config("hard-brake", duration=6.0), frequency=10.0)
    assert env.unwrapped.config.sim == want and env.unwrapped.sim.config == want


def test_config_of_passes_instances_and_none_through() -> None:
    cfg = ReorgEnvConfig(lower="grdf-gt")
    assert config_of(cfg, ReorgEnvConfig) is cfg
    assert config_of(None, ReorgEnvConfig) == ReorgEnvConfig()


@pytest.mark.parametrize("data, field", [
    ({"scenari": "cut-in"}, "config.scenari"),  # a misspelt key
    ({"observation": {"k_nearst": 4}}, "config.observation.k_nearst"),
    ({"observation": 3}, "observation"),  # not a mapping: the dataclass's own check
    ({"duration": "long"}, "duration"),
    ({"lower": "nope"}, "lower"),
    ({"sim": {"frequency": -1.0}}, "frequency"),
    ("cut-in", "config"),
    ([("scenario", "cut-in")], "config"),
])
def test_bad_dicts_name_the_field(data: object, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        config_of(data, ReorgEnvConfig)
    assert err.value.field == field


def test_gymnasium_make_takes_a_dict_config_as_highway_env_does() -> None:
    as_dict = gymnasium.make(REORG_ENV_ID, config={"scenario": "hard-brake", "duration": 4.0,
                                                   "observation": {"k_nearest": 4}})
    as_object = gymnasium.make(REORG_ENV_ID, config=ReorgEnvConfig(
        scenario="hard-brake", duration=4.0, observation=ObservationParams(k_nearest=4)))
    one, other = as_dict.unwrapped, as_object.unwrapped
    assert isinstance(one, PlatoonReorgEnv) and isinstance(other, PlatoonReorgEnv)
    assert one.config == other.config
    a, _ = as_dict.reset(seed=3)
    b, _ = as_object.reset(seed=3)
    assert a.shape == (3 + 4 + 1, 10) and np.array_equal(a, b)
    for action in (1, 3, 0):
        sa, sb = as_dict.step(action), as_object.step(action)
        assert np.array_equal(sa[0], sb[0]) and sa[1] == sb[1]


def test_make_vec_takes_a_dict_config() -> None:
    env = gymnasium.make_vec(REORG_ENV_ID, num_envs=2, config={"lower": "rrl", "duration": 2.0})
    assert isinstance(env.unwrapped, PlatoonReorgVectorEnv)
    assert env.unwrapped.config == ReorgEnvConfig(lower="rrl", duration=2.0)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, 3 + 6 + 1, 10)


def test_from_mapping_refuses_a_class_that_is_not_a_dataclass() -> None:
    with pytest.raises(TypeError):
        from_mapping(dict, {})


def test_keyword_fields_change_the_config_as_its_dict_does() -> None:
    expected = ReorgEnvConfig(scenario="hard-brake", lower="rrl", duration=4.0,
                              observation=ObservationParams(k_nearest=4))  # fmt: skip
    made = [gymnasium.make(REORG_ENV_ID, scenario="hard-brake", lower="rrl", duration=4.0,
                           observation={"k_nearest": 4}),  # fmt: skip
            gymnasium.make(REORG_ENV_ID, config={"scenario": "hard-brake", "lower": "rrl"},
                           duration=4.0, observation={"k_nearest": 4}),  # fmt: skip
            gymnasium.make(REORG_ENV_ID, config=ReorgEnvConfig(lower="rrl", duration=4.0),
                           scenario="hard-brake", observation={"k_nearest": 4})]  # fmt: skip
    assert [m.unwrapped.config for m in made] == [expected] * 3  # type: ignore[attr-defined]
    vec = gymnasium.make_vec(REORG_ENV_ID, num_envs=2, scenario="hard-brake", lower="rrl",
                             duration=4.0, observation={"k_nearest": 4})  # fmt: skip
    assert vec.unwrapped.config == expected  # type: ignore[attr-defined]


def test_a_keyword_sim_dict_changes_the_configs_own_scenario() -> None:
    env = PlatoonReorgEnv(ReorgEnvConfig(scenario="hard-brake"), sim={"frequency": 10.0})
    want = dataclasses.replace(scenario_config("hard-brake"), frequency=10.0)
    assert env.sim.config == want


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"scenari": "cut-in"}, "config.scenari"),  # a misspelt keyword
    ({"config": {"lower": "rrl"}, "lower": "grdf"}, "lower"),  # given both ways
    ({"decision_period": 0}, "decision_period"),  # the field's own range
])  # fmt: skip
def test_bad_keyword_fields_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        gymnasium.make(REORG_ENV_ID, **kwargs)
    assert err.value.field == field
