"""Bad actions, seeds and env configurations raise a ConfigError naming what is wrong,
as Gymnasium's ``space.contains`` reads the action spaces (integer dtype, the space's shape,
in range; floats and bools are not discrete actions; continuous ones finite), and before
anything is taken; what SB3 and Gymnasium's wrappers pass still goes through, bit for bit
as before."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import grdf.rl  # noqa: F401  (registers the envs)
from grdf.errors import ConfigError
from grdf.rl import PlatoonEnvConfig, PlatoonReorgVectorEnv, PlatoonVectorEnv, ReorgEnvConfig
from grdf.rl.env import PlatoonEnv, continuous_action, lanes_action
from grdf.rl.observation import ObservationParams
from grdf.rl.reorg_env import PlatoonReorgEnv, ReorgDriver

NAN, INF = float("nan"), float("inf")
LANES = PlatoonEnvConfig(scenario="hard-brake", duration=2.0)
CONTINUOUS = PlatoonEnvConfig(scenario="hard-brake", duration=2.0, action_type="continuous")
REORG = ReorgEnvConfig(scenario="hard-brake", duration=2.0)

BAD_LANES = [[3, 0, 0], [-1, 0, 0], [7, 9, 100], [0, 0], [0, 0, 0, 0], np.array([0.7, 1.2, 2.9]),
             np.array([0.0, 0.0, 0.0]), [NAN, 0, 0], [True, False, True], "abc", None, 1,
             np.int64(1), np.zeros((3, 1), dtype=np.int64), np.array(["0", "0", "0"])]
BAD_CONTINUOUS = [np.full((3, 2), NAN), np.full((3, 2), INF), np.full((3, 2), -INF),
                  np.zeros(5), np.zeros(6), np.zeros((2, 2)), None, "abc", 0.0,
                  np.zeros((3, 2), dtype=bool), [[0.0, 0.0]] * 2]
BAD_REORG = [4, -1, 1.7, np.float64(2.5), NAN, "1", "x", [1, 2], [1], True, np.bool_(True),
             None, np.array([1.0]), np.array([1, 2]), np.array([[1]]), np.uint8(4)]


def _fresh(env: PlatoonEnv) -> PlatoonEnv:
    env.reset(seed=3)
    return env


@pytest.fixture(scope="module")
def lanes_env() -> PlatoonEnv:
    return PlatoonEnv(LANES)


@pytest.fixture(scope="module")
def continuous_env() -> PlatoonEnv:
    return PlatoonEnv(CONTINUOUS)


@pytest.fixture(scope="module")
def reorg_env() -> PlatoonReorgEnv:
    return PlatoonReorgEnv(REORG)


def _rejected(env: PlatoonEnv, action: Any) -> None:
    """``action`` raises a ConfigError naming "action", and nothing moved."""
    _fresh(env)
    targets, steps = env.driver.targets.copy(), env.sim.step_count
    with pytest.raises(ConfigError) as exc:
        env.step(action)
    assert exc.value.field == "action" and "\n" not in str(exc.value)
    assert env.sim.step_count == steps and np.array_equal(env.driver.targets, targets)


@pytest.mark.parametrize("action", BAD_LANES, ids=repr)
def test_lanes_env_rejects_bad_actions(lanes_env: PlatoonEnv, action: Any) -> None:
    _rejected(lanes_env, action)


@pytest.mark.parametrize("action", BAD_CONTINUOUS, ids=repr)
def test_continuous_env_rejects_bad_actions(continuous_env: PlatoonEnv, action: Any) -> None:
    _rejected(continuous_env, action)


@pytest.mark.parametrize("action", BAD_REORG, ids=repr)
def test_reorg_env_rejects_bad_actions(reorg_env: PlatoonReorgEnv, action: Any) -> None:
    _rejected(reorg_env, action)


def _two_steps(env: PlatoonEnv, action: Any) -> tuple[np.ndarray, float]:
    _fresh(env)
    env.step(action)
    obs, reward, *_ = env.step(action)
    return obs, reward


def _same(env: PlatoonEnv, reference: Any, forms: list[Any]) -> None:
    """Every action of ``forms`` gives bit for bit the episode of ``reference``."""
    want_obs, want_r = _two_steps(env, reference)
    for a in forms:
        obs, r = _two_steps(env, a)
        assert np.array_equal(obs, want_obs) and r == want_r, repr(a)


def test_lanes_action_forms_that_pass(lanes_env: PlatoonEnv) -> None:
    """Lists, tuples and integer arrays of any integer dtype of shape (n,): what
    MultiDiscrete.sample gives and SB3 passes (one row of its (n_envs, n) int64 array)."""
    ref = np.array([1, 0, 2], dtype=np.int64)
    _same(lanes_env, ref, [[1, 0, 2], (1, 0, 2), ref.astype(np.int32), ref.astype(np.uint8),
                           np.stack([ref, ref])[1]])


def test_continuous_action_forms_that_pass(continuous_env: PlatoonEnv) -> None:
    """float32 (the Box's dtype), float64, lists and integers; finite values outside the
    box are clipped to it, as before."""
    ref = np.array([[0.5, -0.1], [1.0, 0.0], [-1.0, 0.1]], dtype=np.float32)
    _same(continuous_env, ref, [ref.astype(np.float64), ref.tolist()])
    outside = ref.astype(np.float64) * np.array([[1.0, 1.0], [5.0, 1.0], [1e9, 1.0]])
    _same(continuous_env, ref, [outside])
    _same(continuous_env, np.zeros((3, 2), np.float32), [np.zeros((3, 2), dtype=np.int64)])


def test_reorg_action_forms_that_pass(reorg_env: PlatoonReorgEnv) -> None:
    """A Python int, NumPy integer scalars (SB3 passes one entry of its (n_envs,) int64
    array), 0-d and one-entry integer arrays."""
    _same(reorg_env, 2, [np.int64(2), np.int32(2), np.uint8(2), np.array(2), np.array([2])])


def test_registered_envs_take_their_own_samples() -> None:
    """Through gymnasium.make's wrappers (order enforcing, passive checker)."""
    cases: list[tuple[str, dict[str, Any]]] = [
        ("grdf/Platoon-v0", {}), ("grdf/Platoon-v0", {"action_type": "continuous"}),
        ("grdf/PlatoonReorg-v0", {})]
    for env_id, kw in cases:
        cfg = (ReorgEnvConfig if "Reorg" in env_id else PlatoonEnvConfig)(
            scenario="hard-brake", duration=1.0, **kw)
        env = gymnasium.make(env_id, config=cfg)
        env.reset(seed=0)
        env.action_space.seed(0)
        for _ in range(2):
            env.step(env.action_space.sample())
        with pytest.raises(ConfigError):
            env.step(None)


def test_vector_env_checks_every_row_before_taking_any() -> None:
    venv = PlatoonVectorEnv(2, LANES)
    venv.reset(seed=0)
    before = [d.targets.copy() for d in venv.drivers]
    for bad in (np.array([[1, 1, 1], [3, 0, 0]]), np.array([[1, 1, 1], [0, 0]], dtype=object),
                np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]), [[1, 1, 1], [True] * 3]):
        with pytest.raises(ConfigError) as exc:
            venv.step(bad)
        assert exc.value.field in ("actions[0]", "actions[1]")
        assert all(np.array_equal(d.targets, t) for d, t in zip(venv.drivers, before))
        assert all(ep.step_count == 0 for ep in venv.batch.episodes)
    for wrong in (None, 1, np.array(1), np.zeros((3, 3), dtype=np.int64)):
        with pytest.raises(ConfigError, match="actions"):
            venv.step(wrong)
    venv.step(np.array([[1, 0, 2], [0, 0, 0]]))
    venv.step([[0, 0, 0], (0, 0, 0)])


def test_continuous_vector_env_rejects_nan_rows() -> None:
    venv = PlatoonVectorEnv(2, CONTINUOUS)
    venv.reset(seed=0)
    a = np.zeros((2, 3, 2), dtype=np.float32)
    a[1, 2, 0] = np.nan
    with pytest.raises(ConfigError) as exc:
        venv.step(a)
    assert exc.value.field == "actions[1]"
    venv.step(np.zeros((2, 3, 2), dtype=np.float32))


def test_reorg_vector_env_rejects_bad_rows() -> None:
    venv = PlatoonReorgVectorEnv(2, REORG)
    venv.reset(seed=0)
    for bad in (np.array([0, 9]), np.array([0.0, 1.0]), [0, True], [0, "1"]):
        with pytest.raises(ConfigError) as exc:
            venv.step(bad)
        assert exc.value.field in ("actions[0]", "actions[1]")
    venv.step(np.array([0, 3]))
    venv.step([1, np.int64(2)])


@pytest.mark.parametrize("seed", [1.5, -1, True, "1", NAN, [0, 1.5], [0, -1], [True, 0],
                                  np.array(1), np.array([0.0, 1.0])],
                         ids=repr)
def test_vector_reset_rejects_bad_seeds(seed: Any) -> None:
    venv = PlatoonVectorEnv(2, LANES)
    with pytest.raises(ConfigError, match="seed"):
        venv.reset(seed=seed)


def test_seeds_of_numpy_integer_types_equal_python_ints() -> None:
    venv = PlatoonVectorEnv(2, LANES)
    want, _ = venv.reset(seed=5)
    for seed in (np.int64(5), [5, 6], [np.int32(5), np.uint64(6)], np.array([5, 6])):
        got, _ = venv.reset(seed=seed)  # type: ignore[arg-type]
        assert np.array_equal(got, want)
    env = PlatoonEnv(LANES)
    want, _ = env.reset(seed=7)
    assert np.array_equal(env.reset(seed=np.int64(7))[0], want)  # type: ignore[arg-type]
    for seed in (1.5, -1, True, "7"):
        with pytest.raises(ConfigError, match="seed"):
            env.reset(seed=seed)  # type: ignore[arg-type]


@pytest.mark.parametrize("build, field", [
    (lambda: PlatoonEnvConfig(decision_period=1.5),  # type: ignore[arg-type]
     "decision_period"),
    (lambda: PlatoonEnvConfig(decision_period=True), "decision_period"),
    (lambda: ReorgEnvConfig(decision_period=2.5),  # type: ignore[arg-type]
     "decision_period"),
    (lambda: ReorgEnvConfig(decide_every=2.5),  # type: ignore[arg-type]
     "decide_every"),
    (lambda: ReorgEnvConfig(reorg=None),  # type: ignore[arg-type]
     "reorg"),
    (lambda: PlatoonEnvConfig(duration=0.01), "duration"),
    (lambda: PlatoonEnvConfig(sim="x"),  # type: ignore[arg-type]
     "sim"),
    (lambda: PlatoonEnvConfig(observation=None),  # type: ignore[arg-type]
     "observation"),
    (lambda: PlatoonEnvConfig(reward={}),  # type: ignore[arg-type]
     "reward"),
    (lambda: ObservationParams(k_nearest=2.5),  # type: ignore[arg-type]
     "k_nearest"),
    (lambda: ObservationParams(k_nearest=True), "k_nearest"),
    (lambda: PlatoonVectorEnv(True, LANES), "num_envs"),
])
def test_bad_env_config_names_its_field(build: Any, field: str) -> None:
    with pytest.raises(ConfigError) as exc:
        build()
    assert exc.value.field == field


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, 8), data=st.data())
def test_checked_actions_equal_the_old_conversions_bit_for_bit(n: int, data: Any) -> None:
    """On every valid action the checks return what the code before them computed:
    ``np.asarray(a, dtype=np.int64).reshape(n)`` (lanes), ``np.clip(np.asarray(a,
    dtype=float).reshape(n, 2), -1, 1)`` (continuous, finite values of any size and
    float32) and ``int(np.asarray(a).reshape(-1)[0])`` (reorg)."""
    lanes = np.array(data.draw(st.lists(st.integers(0, 2), min_size=n, max_size=n)),
                     dtype=data.draw(st.sampled_from([np.int64, np.int32, np.uint8])))
    got = lanes_action(lanes, n)
    want = np.asarray(lanes, dtype=np.int64).reshape(n)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    dtype = data.draw(st.sampled_from([np.float32, np.float64]))
    values = st.floats(-1e9, 1e9, allow_nan=False, width=32 if dtype is np.float32 else 64)
    cont = np.array(data.draw(st.lists(values, min_size=2 * n, max_size=2 * n)),
                    dtype=dtype).reshape(n, 2)
    got_c = continuous_action(cont, n)
    want_c = np.clip(np.asarray(cont, dtype=float).reshape(n, 2), -1.0, 1.0)
    assert got_c.dtype == want_c.dtype and got_c.tobytes() == want_c.tobytes()
    index = data.draw(st.integers(0, 2 ** (n - 1) - 1))
    forms: list[Any] = [int, np.int64, np.array, lambda i: np.array([i])]
    form = data.draw(st.sampled_from(forms))
    driver = ReorgDriver.__new__(ReorgDriver)  # only n_config is needed
    driver.n_config = 2 ** (n - 1)
    assert driver.check_action(form(index)) == int(np.asarray(form(index)).reshape(-1)[0])


@pytest.mark.parametrize("env_id", ["grdf/Platoon-v0", "grdf/PlatoonReorg-v0"])
def test_reset_options_this_env_does_not_read_are_refused(env_id: str) -> None:
    """A reset option the env would ignore (a scenario, a seed passed the wrong way) is a
    ConfigError naming it; None and {} (what check_env, SB3 and the wrappers pass) go."""
    env = gymnasium.make(env_id, config={"duration": 1.0})
    first = env.reset(seed=3)[0]
    np.testing.assert_array_equal(env.reset(seed=3, options={})[0], first)
    for options, field in [({"scenario": "hard-brake"}, "options.scenario"),
                           ({"seed": 4}, "options.seed"), ([("seed", 4)], "options")]:
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            env.reset(seed=3, options=options)  # type: ignore[arg-type]


def test_vector_reset_options_are_its_own_two() -> None:
    venv = PlatoonVectorEnv(2, PlatoonEnvConfig(duration=1.0))
    first = venv.reset(seed=0)[0]
    again = venv.reset(options={"reset_mask": np.array([True, False]), "start_states":
                                [venv.start_states[0], None]})[0]
    np.testing.assert_array_equal(again, first)  # env 0 from its saved start, env 1 kept
    with pytest.raises(ConfigError, match=r"options\.mask.*one of reset_mask, start_states"):
        venv.reset(seed=0, options={"mask": [True, False]})


def test_gymnasium_sync_vector_env_passes_its_reset_mask_through() -> None:
    """Gymnasium's SyncVectorEnv takes reset_mask itself and hands the rest (nothing) on."""
    venv = gymnasium.make_vec("grdf/Platoon-v0", num_envs=2, vectorization_mode="sync",
                              config={"duration": 1.0})
    obs = venv.reset(seed=0)[0]
    venv.step(np.zeros((2, 3), dtype=np.int64))
    again = venv.reset(seed=[0, None], options={"reset_mask": np.array([True, False])})[0]  # type: ignore[arg-type]
    np.testing.assert_array_equal(again[0], obs[0])
