"""``grdf train``: the command line of :func:`grdf.rl.train.train`.

``add_parser(subparsers)`` registers the subcommand; its ``func`` builds a
:class:`~grdf.rl.train.TrainConfig` (bad values raise ``ConfigError``, which the ``grdf``
command turns into one line and exit code 2) and trains.  Rerunning the same command
with the same ``--out`` resumes from the last checkpoint.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path
from typing import Any

from grdf.cliargs import count, json_object, names, out_dir, prepare_out_dir
from grdf.errors import Interrupted, is_interrupt
from grdf.sim.config import SCENARIOS

DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``grdf train`` on the ``grdf`` command's subparsers."""
    t = subparsers.add_parser(
        "train", help="train the upper layer's PPO policy (stable-baselines3)",
        description="PPO with the paper's hyper-parameters (Table DPL) as defaults. "
        "Rerunning a command with the same --out resumes from its last checkpoint.")
    t.add_argument("--method", default="grdf",
                   help="what to train: grdf, grdf-gt, rrl (the paper's methods on "
                   "grdf/PlatoonReorg-v0), platoon-lanes or platoon-continuous (grdf.rl.tasks)")
    t.add_argument("--scenario", type=names(SCENARIOS), default="cut-in",
                   help="comma-separated scenarios, each once; the envs are split among them")
    t.add_argument("--steps", type=count, default=1_000_000,
                   help="env steps (default 1e6; 1e6 and 1_000_000 are read as 1000000)")
    t.add_argument("--envs", type=int, default=8, help="envs stepped together (K)")
    t.add_argument("--workers", type=int, default=DEFAULT_WORKERS,
                   help="processes stepping the envs, this one included (same result for any)")
    t.add_argument("--seed", type=int, default=0, help="env b is seeded seed + b")
    t.add_argument("--out", type=out_dir, default=Path("runs/train"),
                   help="output directory (resumes if present)")
    t.add_argument("--duration", type=float, default=40.0, help="[s] episode length")
    t.add_argument("--lr", type=float, default=3e-4, help="learning rate")
    t.add_argument("--gamma", type=float, default=0.85, help="discount factor")
    t.add_argument("--batch-size", type=int, default=64, help="PPO minibatch size, at most n_steps x envs")
    t.add_argument("--n-steps", type=int, default=128, help="rollout length per env")
    t.add_argument("--n-epochs", type=int, default=10, help="epochs per update")
    t.add_argument("--clip", type=float, default=0.2, help="PPO clip range")
    t.add_argument("--vf-coef", type=float, default=0.5, help="value loss coefficient")
    t.add_argument("--ent-coef", type=float, default=0.0, help="entropy coefficient")
    t.add_argument("--net-arch", default="256,256", help="hidden widths of actor and critic")
    t.add_argument("--normalize", action="store_true",
                   help="VecNormalize observations and rewards")
    t.add_argument("--eval-every", type=count, default=50_000, help="env steps between evaluations")
    t.add_argument("--eval-episodes", type=int, default=10, help="held-out episodes per scenario (0: no periodic evaluation)")
    t.add_argument("--checkpoint-every", type=count, default=20_000,
                   help="env steps between checkpoints")
    t.add_argument("--env-config", type=json_object, default={},
                   help="the env configuration's fields to change, as JSON or a .json file, "
                   "nested as the config is: '{\"reorg\": {\"w_frequency\": 0.6}}' "
                   "(fields: grdf.rl.ReorgEnvConfig, PlatoonEnvConfig)")
    t.add_argument("--torch-threads", type=int, default=1, help="torch.set_num_threads")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    declared = vars(t.parse_args([]))  # every option's dest, before the defaults below
    t.set_defaults(func=run, run=run, recorded=tuple(k for k in declared if k != "quiet"))
    return t


register = add_parser  # the name grdf.cli's COMMANDS modules use


def _net_arch(text: str) -> tuple[int, ...]:
    from grdf.errors import ConfigError

    try:
        return tuple(int(w) for w in text.split(","))
    except ValueError:
        raise ConfigError("net_arch", text, "comma-separated positive integers") from None


def config_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~grdf.rl.train.TrainConfig` of parsed ``grdf train`` options."""
    from grdf.rl.train import PPOParams, TrainConfig

    ppo = PPOParams(learning_rate=args.lr, gamma=args.gamma, batch_size=args.batch_size,
                    n_steps=args.n_steps, n_epochs=args.n_epochs, clip_range=args.clip,
                    vf_coef=args.vf_coef, ent_coef=args.ent_coef,
                    net_arch=_net_arch(args.net_arch))
    return TrainConfig(method=args.method, scenarios=tuple(args.scenario), duration=args.duration,
                       steps=args.steps, envs=args.envs, workers=args.workers, seed=args.seed,
                       ppo=ppo, normalize=args.normalize, eval_every=args.eval_every,
                       eval_episodes=args.eval_episodes, checkpoint_every=args.checkpoint_every,
                       torch_threads=args.torch_threads, env_config=args.env_config)


def command_of(args: argparse.Namespace) -> str:
    """The ``grdf train`` command line that repeats this run, every option spelled out."""
    parts = ["grdf", "train"]
    for key in sorted(args.recorded):  # the options add_parser declared, but --quiet
        value = getattr(args, key)
        flag = "--" + key.replace("_", "-")
        if isinstance(value, bool):
            parts += [flag] if value else []
        elif isinstance(value, dict):
            parts += [flag, json.dumps(value, sort_keys=True)]
        elif isinstance(value, tuple):  # a list option (--scenario)
            parts += [flag, ",".join(value)]
        else:
            parts += [flag, str(value)]
    return shlex.join(parts)


def run(args: argparse.Namespace) -> int:
    """Train as the options say; print where the results are."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError:
        print("grdf: error: grdf train needs the train extra: pip install -e '.[train]' "
              "(torch 2.13.0 CPU, stable-baselines3)", file=sys.stderr)
        return 2
    from grdf.rl.train import train

    config = config_from_args(args)
    prepare_out_dir(args.out, "--out")
    try:
        res = train(config, args.out, progress=not args.quiet, command=command_of(args))
    except (KeyboardInterrupt, SystemError) as exc:  # (SystemError: Ctrl-C in a numba loop)
        if not is_interrupt(exc):
            raise
        raise Interrupted(f"interrupted: {args.out} keeps its last checkpoint; run the same "
                          "command to resume from it") from None
    how = f"resumed from {res.resumed_from} steps, " if res.resumed_from is not None else ""
    print(f"{how}{res.timesteps} env steps, {res.updates} PPO updates in {res.wall_s:.0f} s "
          f"({res.timesteps / max(res.wall_s, 1e-9):.0f} steps/s overall)")
    if res.finished:
        print(f"results in {res.out}: progress.csv, learning_curve.png, model.zip, "
              f"{res.policy.name if res.policy else ''} + policy.json, checkpoint.pkl")
    return 0
