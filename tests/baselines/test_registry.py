"""The method registry, and ``method@policy``: a trained method driven by one's own policy."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from grdf.baselines.registry import is_method, make_controller, method_names
from grdf.cli import main
from grdf.control.reorganise import ReorganisingController
from grdf.errors import ConfigError
from grdf.eval.runner import check_methods
from grdf.rl.policy import load_policy, policy_paths, save_policy
from grdf.rl.shipped import shipped_policy
from grdf.sim.episode import run_episode
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator


def _copy_policy(method: str, stem: Path) -> Path:
    for src, dst in zip(policy_paths(shipped_policy(method)), policy_paths(stem)):
        shutil.copyfile(src, dst)
    return stem


def _digest(name: str) -> str:
    cfg = scenario_config("hard-brake", duration=3.0)
    return run_episode(Simulator(cfg), make_controller(name, cfg), seed=1).digest()


def test_a_method_with_a_copy_of_its_shipped_policy_drives_the_same_episode(tmp_path: Path
                                                                            ) -> None:
    stem = _copy_policy("grdf", tmp_path / "mine")
    name = f"grdf@{stem}"
    assert is_method(name) and name not in method_names()
    assert _digest(name) == _digest("grdf")
    assert make_controller(name, scenario_config("cut-in")).name == name


def test_the_given_policy_not_the_shipped_one_decides(tmp_path: Path) -> None:
    # A copy of the shipped GRDF policy whose action head always prefers configuration 3,
    # (0)(1)(2): every decision the controller logs must be 3 (the shipped one starts at 0).
    shipped = load_policy(shipped_policy("grdf"))
    head = shipped.action_head
    bias = np.full_like(head.bias, -1e6)
    bias[3] = 1e6
    mine = replace(shipped, action_head=replace(head, bias=bias))
    stem = tmp_path / "always3"
    save_policy(mine, stem)
    cfg = scenario_config("hard-brake", duration=2.0)
    controller = make_controller(f"grdf@{stem}", cfg)
    assert isinstance(controller, ReorganisingController)
    run_episode(Simulator(cfg), controller, seed=1)
    asked = {d.configuration for d in controller.decisions}
    assert asked == {3}


def test_a_policy_of_another_lower_layer_or_no_policy_is_refused(tmp_path: Path) -> None:
    rrl = _copy_policy("rrl", tmp_path / "rrl_policy")
    with pytest.raises(ConfigError, match="policy"):
        make_controller(f"grdf@{rrl}", scenario_config("cut-in"))  # trained over RRL's rules
    for bad in (f"grdf@{tmp_path / 'none'}", f"siplc@{rrl}", "grdf@", "nope"):
        assert not is_method(bad) or bad.startswith("grdf@" + str(rrl))
        with pytest.raises(ConfigError, match="method"):
            check_methods([bad])


def test_the_cli_refuses_a_missing_policy_naming_the_option(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--method", f"grdf@{tmp_path / 'none'}", "--out",
                 str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("grdf evaluate: error: argument --method") and "<policy>" in err[-1]
    # the line names the files that are missing, not the list of every method
    assert f"no file {tmp_path / 'none.npz'} and no file {tmp_path / 'none.json'}" in err[-1]
    assert "siplc" not in err[-1]


def test_a_policy_with_one_of_its_two_files_missing_is_refused_naming_that_file(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stem = _copy_policy("rrl", tmp_path / "half")
    policy_paths(stem)[1].unlink()  # the .json
    assert main(["simulate", "--method", f"rrl@{stem}", "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("grdf simulate: error: argument --method")
    assert err[0].endswith(f"no file {stem}.json")
    with pytest.raises(ConfigError, match=f"no file {stem}.json"):
        check_methods(["siplc", f"rrl@{stem}"])
