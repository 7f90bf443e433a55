"""A paper method without its shipped policy is reported missing, not run (grdf reproduce)."""

from __future__ import annotations

from pathlib import Path

import pytest

import grdf.rl.shipped as shipped
from grdf.baselines.registry import make_controller
from grdf.errors import ConfigError
from grdf.eval.reproduce import present_and_missing
from grdf.sim.scenarios import scenario_config


def test_a_method_without_its_policy_is_missing(monkeypatch: pytest.MonkeyPatch,
                                                tmp_path: Path) -> None:
    monkeypatch.setattr(shipped, "POLICY_DIR", tmp_path)  # an empty policy directory
    with pytest.raises(ConfigError, match="policy"):
        make_controller("grdf", scenario_config("cut-in"))
    assert present_and_missing(["siplc", "grdf", "nope", "keep-lane"]) == (
        ["siplc", "keep-lane"], ["grdf", "nope"])
