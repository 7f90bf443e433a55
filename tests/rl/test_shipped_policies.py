"""The policies shipped in the package: what they are, and that they drive without torch."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from grdf.rl.policy import load_policy
from grdf.rl.reorg_env import PlatoonReorgEnv
from grdf.rl.reorg_policy import env_config_of
from grdf.rl.shipped import METHODS, shipped_policy


@pytest.mark.parametrize("method", METHODS)
def test_each_method_ships_a_policy_of_its_own_lower_layer(method: str) -> None:
    policy = load_policy(shipped_policy(method))
    cfg = env_config_of(policy)
    assert cfg.lower == method
    env = PlatoonReorgEnv(cfg)
    assert tuple(policy.observation_shape) == env.obs_shape
    assert policy.action_space == {"kind": "discrete", "n": env.n_configurations, "start": 0}
    train = policy.metadata["training"]
    assert "scripts/train_policies.sh" in json.dumps(policy.metadata) or "grdf train" in str(train)
    assert set(policy.metadata["scenarios"]) == {"cut-in", "hard-brake"}


DRIVE = """
import json, sys
from grdf.cli import main
for method in ("grdf", "grdf-gt", "rrl"):
    assert main(["simulate", "--method", method, "--scenario", "hard-brake", "--duration", "3",
                 "--seed", "1", "--json"]) == 0
print("torch" in sys.modules)
"""


def test_shipped_policies_drive_episodes_without_torch(without_torch: str) -> None:
    proc = subprocess.run([sys.executable, "-c", without_torch + DRIVE], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "False"
    assert proc.stdout.count('"controller"') == 3
