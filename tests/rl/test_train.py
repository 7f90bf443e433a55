"""grdf train: resume after a stop equals an unstopped run, worker layouts agree, outputs, CLI."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from grdf.cli import main
from grdf.errors import ConfigError

torch = pytest.importorskip("torch")
sb3 = pytest.importorskip("stable_baselines3")

from grdf.rl.policy import load_policy  # noqa: E402
from grdf.rl.train import PPOParams, TrainConfig, train  # noqa: E402

# Tiny but complete: 2 envs, 2.4 s episodes (12 decisions), rollouts of 2 x 8 steps (so
# checkpoints fall mid-episode), 4 updates; a checkpoint after every update, evaluations
# after updates 2 and 4.
TINY = TrainConfig(method="platoon-lanes", steps=64, envs=2, workers=1, duration=2.4,
                   eval_every=32, eval_episodes=1, checkpoint_every=16,
                   ppo=PPOParams(n_steps=8, batch_size=8, n_epochs=2, net_arch=(32, 32)))


def _params(out: Path) -> dict[str, np.ndarray]:
    model = sb3.PPO.load(out / "model.zip", device="cpu")
    return {k: v.detach().numpy() for k, v in model.policy.state_dict().items()}


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "progress.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _same_rows(a: list[dict[str, str]], b: list[dict[str, str]]) -> None:
    timing = ("wall_s", "steps_per_s")
    assert [{k: v for k, v in r.items() if k not in timing} for r in a] == \
           [{k: v for k, v in r.items() if k not in timing} for r in b]


@pytest.mark.slow  # ~9 s: three tiny training runs
def test_a_run_stopped_after_two_updates_resumes_to_the_unstopped_runs_result(
        tmp_path: Path) -> None:
    whole = train(TINY, tmp_path / "whole", progress=False)
    assert whole.finished and whole.updates == 4 and whole.resumed_from is None
    stopped = train(TINY, tmp_path / "split", progress=False, stop_after_updates=2)
    assert not stopped.finished and not (tmp_path / "split" / "model.zip").exists()
    resumed = train(TINY, tmp_path / "split", progress=False)
    assert resumed.finished and resumed.resumed_from == 32
    a, b = _params(tmp_path / "whole"), _params(tmp_path / "split")
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    rows = _rows(tmp_path / "whole")
    _same_rows(rows, _rows(tmp_path / "split"))
    # one row per update; evaluations where due; SB3's statistics filled in
    assert [r["update"] for r in rows] == ["1", "2", "3", "4"]
    assert [r["eval_collision_rate"] != "" for r in rows] == [False, True, False, True]
    assert all(r["approx_kl"] != "" for r in rows)
    assert [r["ep_rew_mean"] != "" for r in rows] == [False, True, True, True]  # 12-step episodes
    # the outputs of a finished run
    for name in ("learning_curve.png", "policy.npz", "policy.json", "config.json"):
        assert (tmp_path / "whole" / name).stat().st_size > 0
    doc = json.loads((tmp_path / "whole" / "policy.json").read_text())
    assert len(doc["training"]["git_commit"]) in (7, 40) or doc["training"]["git_commit"] == \
        "unknown"
    assert doc["training"]["versions"]["torch"].startswith("2.13")
    assert doc["observation_layout"]["features"][0] == "presence"
    assert doc["env_config"]["cut-in"]["duration"] == 2.4


def test_a_normalising_run_resumes_with_its_statistics(tmp_path: Path) -> None:
    cfg = TrainConfig(**{**TINY.__dict__, "steps": 32, "eval_episodes": 0, "normalize": True})
    train(cfg, tmp_path / "whole", progress=False)
    train(cfg, tmp_path / "split", progress=False, stop_after_updates=1)
    train(cfg, tmp_path / "split", progress=False)
    a, b = _params(tmp_path / "whole"), _params(tmp_path / "split")
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    doc = json.loads((tmp_path / "whole" / "policy.json").read_text())
    assert doc["normalisation"] == {"clip": 10.0, "epsilon": 1e-8}


@pytest.mark.slow
def test_grdf_train_killed_mid_run_resumes_to_the_unstopped_result(tmp_path: Path) -> None:
    # A real kill (SIGKILL) of the command once its second checkpoint is on disk.
    import signal
    import subprocess
    import sys
    import time

    from grdf.rl.checkpoint import load_checkpoint

    def argv(out: Path) -> list[str]:
        return [sys.executable, "-m", "grdf.cli", "train", "--method", "platoon-lanes",
                "--steps", "320", "--envs", "2",
                "--workers", "2", "--n-steps", "16", "--batch-size", "16", "--n-epochs", "2",
                "--net-arch", "32,32", "--duration", "3", "--eval-episodes", "1",
                "--eval-every", "64", "--checkpoint-every", "32", "--quiet", "--out", str(out)]

    assert subprocess.run(argv(tmp_path / "whole"), timeout=600).returncode == 0
    proc = subprocess.Popen(argv(tmp_path / "killed"))
    ckpt = tmp_path / "killed" / "checkpoint.pkl"
    deadline = time.time() + 300
    while time.time() < deadline:
        got = load_checkpoint(ckpt) if ckpt.exists() else None
        if got is not None and got.timesteps >= 64:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "killed" / "model.zip").exists()
    assert subprocess.run(argv(tmp_path / "killed"), timeout=600).returncode == 0
    a, b = _params(tmp_path / "whole"), _params(tmp_path / "killed")
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    _same_rows(_rows(tmp_path / "whole"), _rows(tmp_path / "killed"))


@pytest.mark.slow  # ~15 s: a real run with a worker process
def test_ctrl_c_of_grdf_train_with_two_workers_is_one_line_and_resumable(tmp_path: Path) -> None:
    # A terminal's Ctrl-C: SIGINT to the whole process group, the env worker included.
    # Before, the worker died of it and closing it raised ConnectionResetError: 66 lines.
    import os
    import signal
    import subprocess
    import sys
    import time

    from grdf.rl.checkpoint import load_checkpoint

    argv = [sys.executable, "-m", "grdf.cli", "train", "--method", "platoon-lanes",
            "--steps", "320", "--envs", "2", "--workers", "2", "--n-steps", "16",
            "--batch-size", "16", "--n-epochs", "2", "--net-arch", "32,32", "--duration", "3",
            "--eval-episodes", "0", "--checkpoint-every", "32", "--quiet", "--out", str(tmp_path)]
    proc = subprocess.Popen(argv, start_new_session=True, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    ckpt = tmp_path / "checkpoint.pkl"
    deadline = time.time() + 300
    while time.time() < deadline and not (ckpt.exists() and load_checkpoint(ckpt)):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == [f"interrupted: {tmp_path} keeps its last checkpoint; "
                                        "run the same command to resume from it"]
    assert subprocess.run(argv, timeout=600).returncode == 0  # and it resumes
    assert (tmp_path / "model.zip").exists()


@pytest.mark.slow  # ~10 s: starts worker processes
def test_one_and_two_worker_processes_train_the_same_policy(tmp_path: Path) -> None:
    cfg = TrainConfig(**{**TINY.__dict__, "steps": 48, "envs": 3, "eval_episodes": 0,
                         "ppo": PPOParams(n_steps=8, batch_size=12, n_epochs=2,
                                          net_arch=(32, 32))})
    one = train(cfg, tmp_path / "one", progress=False)
    two = train(TrainConfig(**{**cfg.__dict__, "workers": 2}), tmp_path / "two", progress=False)
    assert one.timesteps == two.timesteps == 48  # two rollouts of 3 x 8
    a, b = _params(tmp_path / "one"), _params(tmp_path / "two")
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    # and another seed trains another policy
    other = TrainConfig(**{**cfg.__dict__, "seed": 1})
    train(other, tmp_path / "other", progress=False)
    c = _params(tmp_path / "other")
    assert not all(np.array_equal(a[k], c[k]) for k in a)


def test_the_exported_policy_acts_as_the_trained_model(tmp_path: Path) -> None:
    cfg = TrainConfig(**{**TINY.__dict__, "steps": 16, "eval_episodes": 0})
    train(cfg, tmp_path, progress=False)
    model = sb3.PPO.load(tmp_path / "model.zip", device="cpu")
    obs = np.random.default_rng(0).uniform(-1, 1, (1000, *model.observation_space.shape))
    want, _ = model.predict(obs.astype(np.float32), deterministic=True)
    np.testing.assert_array_equal(load_policy(tmp_path / "policy").predict(obs), want)


def test_an_out_directory_of_another_configuration_is_refused(tmp_path: Path) -> None:
    cfg = TrainConfig(**{**TINY.__dict__, "steps": 16, "eval_episodes": 0})
    train(cfg, tmp_path, progress=False)
    with pytest.raises(ConfigError, match=r"out=.*this one differs in seed\)$"):
        train(TrainConfig(**{**cfg.__dict__, "seed": 3}), tmp_path, progress=False)
    with pytest.raises(ConfigError, match=r"this one differs in envs, ppo.gamma\)$"):
        train(TrainConfig(**{**cfg.__dict__, "envs": 3,
                             "ppo": dataclasses.replace(cfg.ppo, gamma=0.9)}),
              tmp_path, progress=False)
    train(TrainConfig(**{**cfg.__dict__, "steps": 32, "workers": 2}), tmp_path, progress=False)


@pytest.mark.parametrize("argv, field", [
    (["--envs", "0"], "envs"),
    (["--method", "nope"], "method"),
    (["--scenario", "cut-in,rain"], "scenario"),
    (["--scenario", "cut-in,free,cut-in"], "scenario"),  # each once
    (["--scenario", "cut-in,"], "scenario"),  # an empty name: a typo, refused as elsewhere
    (["--envs", "2", "--n-steps", "16", "--batch-size", "33"], "batch_size"),  # > 2 x 16
    (["--net-arch", "256,x"], "net_arch"),
    (["--gamma", "1.5"], "gamma"),
    (["--workers", "9"], "workers"),
    (["--steps", "1.5e0"], "--steps"),
    (["--steps", "nan"], "--steps"),
    (["--steps", "2e9"], "steps"),
    (["--eval-every", "1e-3"], "--eval-every"),
    (["--env-config", "{"], "--env-config"),
    (["--env-config", "[1, 2]"], "--env-config"),
    (["--env-config", "missing.json"], "--env-config"),
    (["--env-config", '{"reorg": {"w_freq": 1}}'], "env_config.reorg.w_freq"),
    (["--env-config", '{"scenario": "free"}'], "env_config.scenario"),
    (["--method", "platoon-lanes", "--env-config", '{"action_type": "continuous"}'],
     "env_config.action_type"),
])
def test_bad_train_options_give_one_line_and_exit_2(argv: list[str], field: str,
                                                    capsys: pytest.CaptureFixture[str],
                                                    tmp_path: Path) -> None:
    # a tiny budget first (argv may override it): a refusal that fails trains for seconds
    assert main(["train", "--out", str(tmp_path), "--steps", "16", "--quiet", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0] and "Traceback" not in err[0]


@pytest.mark.parametrize("where, why", [
    ("a_file", "an existing file"),
    ("a_file/run", "a writable directory"),  # a directory cannot be made under a file
])
def test_an_out_that_cannot_be_a_directory_gives_one_line_and_exit_2(
        where: str, why: str, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    (tmp_path / "a_file").write_text("not a run\n")
    out = tmp_path / where
    assert main(["train", "--out", str(out), "--steps", "16", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and why in err[0]
    assert (tmp_path / "a_file").read_text() == "not a run\n"


def test_an_empty_out_is_refused_not_the_current_directory(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``--out ""`` (an unset shell variable) is refused; before, it trained into the
    current directory."""
    monkeypatch.chdir(tmp_path)
    assert main(["train", "--out", "", "--steps", "16", "--envs", "2", "--n-steps", "8",
                 "--batch-size", "8", "--workers", "1", "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


DAMAGES = [  # (file, its new bytes or None to remove it, the refusal)
    ("checkpoint.pkl", b"garbage\n", "checkpoint.pkl is not a whole grdf checkpoint"),
    ("checkpoint.pkl", b"\x80\x05\x95", "checkpoint.pkl is not a whole grdf checkpoint"),  # cut
    ("checkpoint.pkl", b"\x80\x04K\x01.", "checkpoint.pkl is not a whole grdf checkpoint"),  # 1
    ("config.json", b"{bad", "config.json is not valid JSON"),
    ("config.json", b"[1, 2]", "config.json is not the configuration of a grdf train run"),
    ("config.json", None, "checkpoint.pkl has no config.json beside it"),
    ("progress.csv", b"x,y\n1,2\n", "progress.csv is not this run's log (columns ['x', 'y'])"),
    ("progress.csv", b"update,timesteps\n1,8,9\n", "progress.csv is not this run's log (rows"),
]


def every_file(d: Path) -> dict[str, bytes]:
    """Every file under ``d`` (the TensorBoard log's ``tb/`` too) with its bytes."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("name, damage, refusal", DAMAGES, ids=lambda v: str(v)[:24])
def test_a_damaged_run_directory_is_one_line_and_left_as_it_is(
        name: str, damage: bytes | None, refusal: str, capsys: pytest.CaptureFixture[str],
        tmp_path: Path) -> None:
    # a run of 16 steps, then one of its files damaged, then the same run with 32 steps
    argv = ["train", "--method", "platoon-lanes", "--steps", "16", "--envs", "2",
            "--workers", "1", "--n-steps", "8", "--batch-size", "8", "--duration", "2",
            "--eval-episodes", "0", "--quiet", "--out", str(tmp_path)]
    assert main(argv) == 0
    if damage is None:
        (tmp_path / name).unlink()
    else:
        (tmp_path / name).write_bytes(damage)
    before = every_file(tmp_path)
    capsys.readouterr()
    assert main([*argv[:4], "32", *argv[5:]]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and refusal in err[0] and "nothing was changed" in err[0], err
    assert every_file(tmp_path) == before


def test_an_older_log_with_fewer_columns_still_resumes(tmp_path: Path) -> None:
    argv = ["train", "--method", "platoon-lanes", "--steps", "16", "--envs", "2",
            "--workers", "1", "--n-steps", "8", "--batch-size", "8", "--duration", "2",
            "--eval-episodes", "0", "--quiet", "--out", str(tmp_path)]
    assert main(argv) == 0
    (tmp_path / "progress.csv").write_text("update,timesteps\n1,16\n")
    assert main([*argv[:4], "32", *argv[5:]]) == 0
    rows = (tmp_path / "progress.csv").read_text().splitlines()
    assert rows[1].startswith("1,16,,") and rows[2].startswith("2,32,")


def test_grdf_train_runs_and_resumes_from_the_command_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["train", "--steps", "32", "--envs", "2", "--workers", "1", "--n-steps", "16",
            "--batch-size", "16", "--n-epochs", "1", "--net-arch", "16", "--duration", "2",
            "--eval-episodes", "1", "--out", str(tmp_path), "--quiet", "--method", "platoon-lanes"]
    assert main(argv) == 0
    assert "32 env steps, 1 PPO updates" in capsys.readouterr().out
    doc = json.loads((tmp_path / "policy.json").read_text())
    assert doc["training"]["command"].startswith("grdf train ")
    assert "--net-arch 16" in doc["training"]["command"]
    assert main([*argv[:2], "6.4e1", *argv[3:]]) == 0  # a larger budget goes on from 32
    assert "resumed from 32 steps, 64 env steps" in capsys.readouterr().out


def test_grdf_train_without_the_train_extra_says_so_in_one_line(tmp_path: Path,
                                                                without_torch: str) -> None:
    import subprocess
    import sys

    code = without_torch + ("from grdf.cli import main\n"
                            f"sys.exit(main(['train', '--out', {str(tmp_path)!r}]))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "grdf: error: grdf train needs the train extra: pip install -e '.[train]' "
        "(torch 2.13.0 CPU, stable-baselines3)"]


def test_tensorboard_gets_each_update_at_its_own_env_step(tmp_path: Path) -> None:
    pytest.importorskip("tensorboard")  # optional: the log is written only when installed
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    cfg = TrainConfig(**{**TINY.__dict__, "steps": 32})
    train(cfg, tmp_path, progress=False)
    events = EventAccumulator(str(tmp_path / "tb"))
    events.Reload()
    assert [e.step for e in events.Scalars("train/loss")] == [16, 32]
    assert [e.step for e in events.Scalars("eval/collision_rate")] == [32]
    rows = _rows(tmp_path)
    assert [e.value for e in events.Scalars("train/loss")] == pytest.approx(
        [float(r["loss"]) for r in rows], rel=1e-5)


def test_the_recorded_command_repeats_the_run_option_for_option() -> None:
    # The command written into a policy's provenance must parse back to the same options
    # (every declared option, nothing internal such as the subcommand's handler, no --quiet).
    import shlex

    from grdf.cli import build_parser
    from grdf.commands.train import command_of

    argv = ["train", "--method", "grdf", "--scenario", "cut-in,hard-brake", "--steps", "777",
            "--normalize", "--lr", "0.001", "--quiet",
            "--env-config", '{"reorg": {"w_frequency": 0.6}, "decide_every": 2}']
    args = build_parser().parse_args(argv)
    words = shlex.split(command_of(args))
    assert words[:2] == ["grdf", "train"] and "--quiet" not in words
    assert not {"--func", "--run", "--command", "--recorded"} & set(words)
    again = vars(build_parser().parse_args(words[1:]))
    want = vars(args)
    assert {k: again[k] for k in args.recorded} == {k: want[k] for k in args.recorded}
    assert len(args.recorded) == 23 and "steps" in args.recorded and "quiet" not in args.recorded


@pytest.mark.parametrize("text, steps", [("1e6", 1_000_000), ("2.5e5", 250_000),
                                         ("1_000_000", 1_000_000), (" 64 ", 64)])
def test_step_budgets_may_be_written_as_1e6(
        text: str, steps: int) -> None:
    # The help says "default 1e6": the budget options read it as the integer it names.
    from grdf.cli import build_parser
    from grdf.commands.train import config_from_args

    args = build_parser().parse_args(["train", "--steps", text, "--eval-every", text,
                                      "--checkpoint-every", text])
    config = config_from_args(args)
    assert (config.steps, config.eval_every, config.checkpoint_every) == (steps,) * 3


def test_the_default_method_is_the_papers_grdf() -> None:
    from grdf.cli import build_parser
    from grdf.commands.train import config_from_args

    args = build_parser().parse_args(["train"])
    assert config_from_args(args).method == args.method == "grdf"
    assert TrainConfig().method == "grdf"


def test_env_config_changes_reach_every_scenarios_env_and_nothing_else(tmp_path: Path) -> None:
    from grdf.cli import build_parser
    from grdf.commands.train import config_from_args
    from grdf.rl import ReorgEnvConfig
    from grdf.rl.observation import ObservationParams
    from grdf.rl.reorg_reward import ReorgRewardParams
    from grdf.sim.scenarios import scenario_config

    changes = '{"observation": {"k_nearest": 4}, "reorg": {"w_frequency": 0.6}}'
    (tmp_path / "env.json").write_text(changes)
    for given in (changes, str(tmp_path / "env.json")):
        args = build_parser().parse_args(["train", "--method", "grdf-gt", "--duration", "8",
                                          "--scenario", "cut-in,hard-brake",
                                          "--env-config", given])
        got = [kw["config"] for kw in config_from_args(args).scenario_kwargs()]
        assert got == [ReorgEnvConfig(scenario=s, duration=8.0, lower="grdf-gt",
                                      observation=ObservationParams(k_nearest=4),
                                      reorg=ReorgRewardParams(w_frequency=0.6))
                       for s in ("cut-in", "hard-brake")]
    # a sim change applies to each scenario's own simulator configuration
    args = build_parser().parse_args(["train", "--scenario", "cut-in,hard-brake", "--env-config",
                                      '{"sim": {"traffic": {"spawn_gap": 25.0}}}'])
    for kw, s in zip(config_from_args(args).scenario_kwargs(), ("cut-in", "hard-brake")):
        base = scenario_config(s)
        assert kw["config"].sim == dataclasses.replace(
            base, traffic=dataclasses.replace(base.traffic, spawn_gap=25.0))
    # without changes, a run's identity is what it was before the option (old runs resume)
    assert "env_config" not in TrainConfig().identity()
    assert TrainConfig(env_config={"decide_every": 2}).identity()["env_config"] == {
        "decide_every": 2}


def test_a_policy_trained_with_env_changes_is_evaluated_with_them(tmp_path: Path) -> None:
    from grdf.rl.reorg_policy import check_policy_fits, env_config_of
    from grdf.sim.scenarios import scenario_config

    cfg = TrainConfig(**{**TINY.__dict__, "method": "grdf", "steps": 16, "eval_episodes": 0,
                         "env_config": {"observation": {"k_nearest": 4}, "decide_every": 2}})
    train(cfg, tmp_path, progress=False)
    pol = load_policy(tmp_path / "policy")
    env_cfg = env_config_of(pol, "hard-brake")
    assert (env_cfg.observation.k_nearest, env_cfg.decide_every, env_cfg.scenario) == (
        4, 2, "hard-brake")
    assert pol.observation_shape == (3 + 4 + 1, 10)
    check_policy_fits(pol, env_cfg, scenario_config("hard-brake"), tmp_path / "policy")
