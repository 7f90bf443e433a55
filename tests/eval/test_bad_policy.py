"""A damaged or mismatched policy file for ``grdf@<policy>``: one clear error naming the file,
and ``grdf evaluate`` prints one line and exits 2 (no traceback)."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from grdf.cli import main
from grdf.errors import ConfigError, InputError
from grdf.rl.policy import load_policy
from grdf.rl.reorg_policy import policy_controller
from grdf.rl.shipped import POLICY_DIR
from grdf.sim.config import PlatoonConfig, SimConfig


def _copy(tmp_path: Path, edit_json: Callable[[dict], object] | None = None,
          npz_bytes: bytes | None = None, json_text: str | None = None) -> Path:
    """The shipped grdf policy copied to tmp_path/p, its JSON or .npz then damaged."""
    stem = tmp_path / "p"
    shutil.copy(POLICY_DIR / "grdf.npz", stem.with_suffix(".npz"))
    doc = json.loads((POLICY_DIR / "grdf.json").read_text())
    if edit_json is not None:
        edit_json(doc)
    stem.with_suffix(".json").write_text(json_text if json_text is not None else json.dumps(doc))
    if npz_bytes is not None:
        stem.with_suffix(".npz").write_bytes(npz_bytes)
    return stem


DAMAGES: dict[str, dict] = {
    "json not json": {"json_text": "{bad"},
    "json a list": {"json_text": "[1, 2]"},
    "no activation": {"edit_json": lambda d: d.pop("activation")},
    "no action_space": {"edit_json": lambda d: d.pop("action_space")},
    "unknown activation": {"edit_json": lambda d: d.update(activation="gelu")},
    "observation_shape not the weights'": {"edit_json": lambda d: d.update(observation_shape=[5, 5])},
    "observation_shape [11, 10]": {"edit_json": lambda d: d.update(observation_shape=[11, 10])},
    "action n 7, head 4": {"edit_json": lambda d: d["action_space"].update(n=7)},
    "action_space a string": {"edit_json": lambda d: d.update(action_space="discrete")},
    "garbage npz": {"npz_bytes": b"garbage"},
    "empty npz": {"npz_bytes": b""},
}


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_damaged_policy_is_one_input_error_naming_the_file(tmp_path: Path, damage: str) -> None:
    stem = _copy(tmp_path, **DAMAGES[damage])
    with pytest.raises(InputError) as info:
        load_policy(stem)
    assert str(tmp_path / "p") in str(info.value) and "\n" not in str(info.value)


def test_npz_missing_a_layer_is_rejected(tmp_path: Path) -> None:
    stem = _copy(tmp_path)
    with np.load(POLICY_DIR / "grdf.npz") as data:
        arrays = {k: data[k] for k in data.files if not k.startswith("value_head")}
    np.savez(stem.with_suffix(".npz"), **arrays)
    with pytest.raises(InputError, match="value_head"):
        load_policy(stem)


def test_policy_for_another_platoon_size_is_rejected_naming_it(tmp_path: Path) -> None:
    stem = _copy(tmp_path)
    with pytest.raises(InputError, match=str(stem)):
        policy_controller("grdf", SimConfig(platoon=PlatoonConfig(size=4)), stem)
    policy_controller("grdf", SimConfig(), stem)  # the platoon it was trained for


@pytest.mark.parametrize("obs", [np.full((10, 10), np.nan), np.full((10, 10), np.inf),
                                 np.zeros((0, 10, 10)), np.full((10, 10), "a")])
def test_predict_rejects_non_finite_and_empty_observations(obs: np.ndarray) -> None:
    pol = load_policy(POLICY_DIR / "grdf")
    with pytest.raises(ConfigError, match="^obs="):
        pol.predict(obs)
    with pytest.raises(ConfigError, match="^obs="):
        pol.value(obs)


def test_valid_observations_still_predict_the_same() -> None:
    pol = load_policy(POLICY_DIR / "grdf")
    obs = np.random.default_rng(0).uniform(-1, 1, (20, 10, 10))
    batch = pol.predict(obs)
    assert [int(pol.predict(o)) for o in obs] == batch.tolist()
    assert int(pol.predict(obs[0].tolist())) == batch[0]


@pytest.mark.parametrize("damage", ["json not json", "no activation", "action n 7, head 4",
                                    "observation_shape [11, 10]"])
def test_evaluate_with_a_damaged_policy_prints_one_line_and_exits_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], damage: str) -> None:
    stem = _copy(tmp_path, **DAMAGES[damage])
    # the brief's command (default workers, progress bar on): the policy is checked before
    # the first episode, so stderr holds the one error line only
    argv = ["evaluate", "--method", f"grdf@{stem}", "--episodes", "1", "--duration", "1",
            "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("grdf: error:") and len(err.splitlines()) == 1 and str(stem) in err


def test_evaluate_with_another_methods_policy_names_it(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    stem = tmp_path / "r"
    for ext in (".npz", ".json"):
        shutil.copy((POLICY_DIR / "rrl").with_suffix(ext), stem.with_suffix(ext))
    argv = ["evaluate", "--method", f"grdf@{stem}", "--episodes", "1", "--duration", "1",
            "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(stem) in err and "'rrl'" in err
