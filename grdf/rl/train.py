"""PPO training of the upper layer with stable-baselines3 (Section IV, Table "DPL").

``train(TrainConfig(...), out)`` trains SB3's PPO on K envs of a :mod:`grdf.rl.tasks`
method, stepped by :class:`grdf.rl.sb3_vec.ShardedVecEnv` (one ``SimulatorBatch`` per
process, ``workers`` processes), and writes into ``out``:

- ``config.json``: the run's configuration (a rerun with another one is refused);
- ``progress.csv``: one row per PPO update (env steps, wall time, steps/s, mean episode
  reward and length over the last 100 episodes, SB3's training statistics) with the
  periodic evaluation on held-out seeds (collision rate, mean speed, mean reward) in the
  rows where it ran; ``tb/`` the same for TensorBoard when it is installed;
- ``checkpoint.pkl`` every ``checkpoint_every`` env steps (:mod:`grdf.rl.checkpoint`);
  rerunning the same command resumes from it, and the resumed run gives the same
  parameters as an unstopped one (tested);
- at the end ``model.zip`` (SB3), ``policy.npz`` + ``policy.json`` (the NumPy policy of
  :mod:`grdf.rl.policy`) and ``learning_curve.png``.

Defaults are the paper's (Table "DPL"): 1e6 steps, learning rate 3e-4 (printed "3^-4"),
gamma 0.85, batch 64, clip 0.2, 128 forward steps (SB3's ``n_steps``, per env, so a
rollout is 128 K steps), value coefficient 0.5, entropy coefficient 0.  The table's
"target update rate 0.0" has no PPO counterpart and is not used.  The paper's network,
"one hidden layer and two fully connected layers of 256", is read as SB3's
``net_arch=dict(pi=[256, 256], vf=[256, 256])``: the input layer into a 256 hidden layer,
then a 256 x 256 fully connected layer, then the output layer, for the actor and for the
critic (the architecture of highway-env's SB3 PPO example the paper's setting follows).
Not in the paper, SB3's defaults: 10 epochs per update, GAE lambda 0.95, gradient clip
0.5, tanh activations.

Determinism: one seed gives one run, whatever ``workers`` (env b is seeded seed + b, the
policy sees the envs in one order; tested), with ``torch_threads`` fixed.  torch runs
one thread by default: the MLP is small (batches of 64 and of K), so more threads only
fight the env workers for the two cores.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from grdf.errors import ConfigError, InputError, check_bool_fields, check_range
from grdf.rl.checkpoint import (
    CHECKPOINT,
    Checkpoint,
    load_checkpoint,
    restore_rng_states,
    rng_states,
    save_checkpoint,
)
from grdf.rl.shards import EnvBlock
from grdf.rl.tasks import TrainTask, get_task
from grdf.run_files import (
    GO_ON,
    differing_fields,
    fields_phrase,
    hold_run_dir,
    no_config_beside,
    read_run_config,
    replacing,
    write_run_config,
)
from grdf.sim.config import MAX_DURATION, check_instance
from grdf.sim.scenarios import SCENARIOS

LOG = "progress.csv"  # the run's CSV log, one row per PPO update
LOG_COLUMNS = ("update", "timesteps", "wall_s", "steps_per_s", "ep_rew_mean", "ep_len_mean",
               "loss", "policy_gradient_loss", "value_loss", "entropy_loss", "approx_kl",
               "clip_fraction", "explained_variance", "eval_collision_rate",
               "eval_mean_speed", "eval_mean_reward")
ACTIVATIONS = ("tanh", "relu")


@dataclass(frozen=True)
class PPOParams:
    """PPO's hyper-parameters: the paper's Table "DPL" where it gives them."""

    learning_rate: float = 3e-4  # [-] Table DPL (printed "3^-4")
    gamma: float = 0.85  # [-] Table DPL: decisions are 0.2 s apart, so a ~1.3 s horizon
    batch_size: int = 64  # [-] Table DPL: minibatch size
    clip_range: float = 0.2  # [-] Table DPL
    n_steps: int = 128  # [-] Table DPL "forward steps": rollout length per env
    vf_coef: float = 0.5  # [-] Table DPL
    ent_coef: float = 0.0  # [-] Table DPL
    n_epochs: int = 10  # [-] not in the paper: SB3's default
    gae_lambda: float = 0.95  # [-] not in the paper: SB3's default
    max_grad_norm: float = 0.5  # [-] not in the paper: SB3's default
    net_arch: tuple[int, ...] = (256, 256)  # hidden widths of actor and critic (module doc)
    activation: str = "tanh"  # SB3's default

    def __post_init__(self) -> None:
        check_range("learning_rate", self.learning_rate, 0.0, 1.0, low_open=True)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_range("batch_size", self.batch_size, 1, 1 << 20)
        check_range("clip_range", self.clip_range, 0.0, 1.0, low_open=True)
        check_range("n_steps", self.n_steps, 2, 1 << 20)
        check_range("vf_coef", self.vf_coef, 0.0, 100.0)
        check_range("ent_coef", self.ent_coef, 0.0, 100.0)
        check_range("n_epochs", self.n_epochs, 1, 1000)
        check_range("gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_range("max_grad_norm", self.max_grad_norm, 0.0, None, low_open=True)
        if not self.net_arch or any(int(w) < 1 for w in self.net_arch):
            raise ConfigError("net_arch", self.net_arch, "one or more positive widths")
        if self.activation not in ACTIVATIONS:
            raise ConfigError("activation", self.activation, f"one of {', '.join(ACTIVATIONS)}")


@dataclass(frozen=True)
class TrainConfig:
    """A training run: method, traffic, budget, layout, seeds, evaluation, checkpoints."""

    method: str = "grdf"  # a grdf.rl.tasks name: the paper's method by default
    scenarios: tuple[str, ...] = ("cut-in",)  # envs split into equal contiguous blocks
    duration: float = 40.0  # [s] episode length
    steps: int = 1_000_000  # [-] env steps (Table DPL); rounded up to whole rollouts
    envs: int = 8  # [-] K envs stepped together
    workers: int = 2  # [-] processes stepping them (this one included)
    seed: int = 0  # [-] env b is seeded seed + b; PPO's torch/NumPy seed
    ppo: PPOParams = field(default_factory=PPOParams)
    normalize: bool = False  # VecNormalize of observations and rewards (features are scaled)
    eval_every: int = 50_000  # [env steps] between evaluations on held-out seeds
    eval_episodes: int = 10  # [-] per scenario
    eval_seed: int = 1_000_000  # [-] held-out seeds eval_seed ... (training uses seed + b)
    checkpoint_every: int = 20_000  # [env steps] between checkpoints
    torch_threads: int = 1  # [-] see the module doc
    # the env configuration's fields to change, nested as it is (grdf train --env-config):
    # e.g. {"reorg": {"w_frequency": 0.6}}; scenario, duration and the method's own are fixed
    env_config: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_bool_fields(self)
        get_task(self.method)
        if not self.scenarios:
            raise ConfigError("scenario", "", f"one or more of {', '.join(SCENARIOS)}")
        for s in self.scenarios:
            if s not in SCENARIOS:
                raise ConfigError("scenario", s, f"one or more of {', '.join(SCENARIOS)}")
        if len(set(self.scenarios)) != len(self.scenarios):
            raise ConfigError("scenario", ",".join(self.scenarios),
                              "each scenario once (the envs are split equally among them)")
        check_range("duration", self.duration, 0.0, MAX_DURATION, low_open=True)
        check_range("steps", self.steps, 1, 10**9)
        check_range("envs", self.envs, len(self.scenarios), 1024)
        check_range("workers", self.workers, 1, min(self.envs, 64))
        check_instance("ppo", self.ppo, PPOParams)
        if self.ppo.batch_size > self.rollout():  # SB3 would take the rollout as one batch
            raise ConfigError("batch_size", self.ppo.batch_size, f"at most one rollout, n_steps "
                              f"x envs = {self.ppo.n_steps} x {self.envs} = {self.rollout()}")
        check_range("seed", self.seed, 0, 2**31 - 1 - self.envs)
        check_range("eval_every", self.eval_every, 1, None)
        check_range("eval_episodes", self.eval_episodes, 0, 1000)
        check_range("eval_seed", self.eval_seed, 0, 2**31 - 1 - self.eval_episodes)
        check_range("checkpoint_every", self.checkpoint_every, 1, None)
        check_range("torch_threads", self.torch_threads, 1, 64)
        self.scenario_kwargs()  # a bad env_config change is refused here, naming its field

    @property
    def task(self) -> TrainTask:
        """The method's task."""
        return get_task(self.method)

    def rollout(self) -> int:
        """[env steps] per PPO update."""
        return self.ppo.n_steps * self.envs

    def scenario_kwargs(self) -> list[dict[str, Any]]:
        """The env kwargs of each scenario."""
        return [self.task.env_kwargs(s, self.duration, self.env_config) for s in self.scenarios]

    def blocks(self) -> list[EnvBlock]:
        """The K envs as one block per scenario (equal shares, in order)."""
        edges = [self.envs * k // len(self.scenarios) for k in range(len(self.scenarios) + 1)]
        return [EnvBlock(self.task.env_id, b - a, kw)
                for a, b, kw in zip(edges[:-1], edges[1:], self.scenario_kwargs())]

    def identity(self) -> dict[str, Any]:
        """What a resumed run must share with the stopped one (all but steps and workers)."""
        d = dataclasses.asdict(self)
        for k in ("steps", "workers"):
            d.pop(k)
        if not d["env_config"]:  # no changes: the identity of runs made before the option
            d.pop("env_config")
        return json.loads(json.dumps(d))


class TrainResult(NamedTuple):
    """What a call of :func:`train` did."""

    out: Path
    timesteps: int  # [-] env steps done
    updates: int  # [-] PPO updates done
    finished: bool  # the budget was reached and the policy exported
    resumed_from: int | None  # [-] env steps of the checkpoint it resumed from
    wall_s: float  # [s] training wall time, across resumes
    policy: Path | None  # policy.npz when finished


# ----------------------------------------------------------------------------- the run
class RunLog:
    """The CSV log: one row per update; truncated to a checkpoint's rows on resume."""

    def __init__(self, path: Path, rows: list[dict[str, str]]) -> None:
        self.path = path
        with replacing(path) as tmp, open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, LOG_COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        self.rows = len(rows)

    def write(self, row: dict[str, Any]) -> None:
        """Append one row (missing columns empty)."""
        with open(self.path, "a", newline="") as fh:
            csv.DictWriter(fh, LOG_COLUMNS).writerow(
                {k: _cell(row.get(k)) for k in LOG_COLUMNS})
        self.rows += 1


def saved_rows(path: Path, keep_rows: int | None) -> list[dict[str, str]]:
    """The first ``keep_rows`` rows of a run's CSV log (none without a checkpoint, or
    without a log), or InputError when it holds columns the log does not have (not this
    run's log, or damaged); fewer columns are fine (an older log: the new ones stay empty)."""
    if keep_rows is None or not path.is_file():
        return []
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)[:keep_rows]
    unknown = sorted(set(reader.fieldnames or ()) - set(LOG_COLUMNS))
    if unknown or any(None in r for r in rows):
        what = f"columns {unknown[:4]}" if unknown else "rows longer than its header"
        raise InputError("out", f"{path} is not this run's log ({what}); {GO_ON}")
    return rows


def _cell(v: Any) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return ""
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _crossed(before: int, after: int, every: int) -> bool:
    """Whether a multiple of ``every`` lies in (before, after]."""
    return after // every > before // every


class Run:
    """One training run's bookkeeping between PPO updates: log rows, evaluations,
    checkpoints (see the module doc)."""

    def __init__(self, config: TrainConfig, out: Path, sharded: Any, vec_normalize: Any,
                 ckpt: Checkpoint | None, rows: list[dict[str, str]]) -> None:
        self.config, self.out = config, out
        self.sharded, self.vec_normalize = sharded, vec_normalize
        self.log = RunLog(out / LOG, rows)  # the rows up to the checkpoint
        self.logged = 0 if ckpt is None else ckpt.timesteps  # env steps of the last row
        self.wall0 = 0.0 if ckpt is None else ckpt.wall_s
        self.t0 = time.perf_counter()
        self.last = (self.logged, self.wall0)  # (timesteps, wall) of the last row

    def wall(self) -> float:
        """[s] training wall time so far, across resumes."""
        return self.wall0 + time.perf_counter() - self.t0

    def boundary(self, model: Any, final: bool = False) -> None:
        """After an update: its log row, the evaluation and the checkpoint when due."""
        ts = int(model.num_timesteps)
        if ts == self.logged:
            return
        before, self.logged = self.logged, ts
        row = self._row(model, ts)
        if self.config.eval_episodes and (final or _crossed(before, ts, self.config.eval_every)):
            ev = self.evaluate(model)
            row.update(eval_collision_rate=ev.collision_rate, eval_mean_speed=ev.mean_speed,
                       eval_mean_reward=ev.mean_reward)
            for k in ("collision_rate", "mean_speed", "mean_reward"):
                model.logger.record(f"eval/{k}", getattr(ev, k))
        self.log.write(row)
        model.logger.dump(ts)  # this update's train/* and eval/* at its own env step
        if final or _crossed(before, ts, self.config.checkpoint_every):
            self.checkpoint(model)

    def _row(self, model: Any, ts: int) -> dict[str, Any]:
        wall = self.wall()
        rate = (ts - self.last[0]) / max(wall - self.last[1], 1e-9)
        self.last = (ts, wall)
        eps = list(model.ep_info_buffer or [])
        row: dict[str, Any] = {
            "update": ts // self.config.rollout(), "timesteps": ts, "wall_s": wall,
            "steps_per_s": rate,
            "ep_rew_mean": float(np.mean([e["r"] for e in eps])) if eps else None,
            "ep_len_mean": float(np.mean([e["l"] for e in eps])) if eps else None}
        stats = model.logger.name_to_value
        for k in LOG_COLUMNS[6:13]:
            row[k] = stats.get(f"train/{k}")
        return row

    def evaluate(self, model: Any) -> Any:
        """The current policy (as the NumPy policy it would ship as) on held-out seeds."""
        from grdf.rl.evaluation import evaluate
        from grdf.rl.export import numpy_policy

        policy = numpy_policy(model, self.vec_normalize)
        c = self.config
        return evaluate(policy.predict, c.task.env_id, c.scenario_kwargs(), c.eval_episodes,
                        c.eval_seed)

    def checkpoint(self, model: Any) -> Path:
        """Save everything a resumed run needs."""
        buf = io.BytesIO()
        model.save(buf)
        vn = None
        if self.vec_normalize is not None:
            v = self.vec_normalize
            vn = {"obs_rms": v.obs_rms, "ret_rms": v.ret_rms, "returns": v.returns.copy()}
        ckpt = Checkpoint(buf.getvalue(), self.sharded.get_state(), rng_states(), vn,
                          self.log.rows, self.wall(), int(model.num_timesteps))
        return save_checkpoint(self.out / CHECKPOINT, ckpt)


def _make_callback(run: Run, total: int, progress: bool,
                   stop_after_updates: int | None) -> Any:
    """SB3 callback: the progress bar, and the run's bookkeeping between updates."""
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class Loop(BaseCallback):
        """Progress bar and run bookkeeping at SB3's callback points."""

        def __init__(self) -> None:
            super().__init__()
            self.bar: Any = None  # the tqdm bar, opened when training starts

        def _on_training_start(self) -> None:
            self.bar = tqdm(total=total, initial=int(self.model.num_timesteps), unit="step",
                            disable=not progress, smoothing=0.05, dynamic_ncols=True)

        def _on_rollout_start(self) -> None:
            run.boundary(self.model)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            eps = self.model.ep_info_buffer
            if eps and self.n_calls % 20 == 0:
                self.bar.set_postfix(ep_rew=f"{np.mean([e['r'] for e in eps]):.2f}",
                                     refresh=False)
            # stop (as a kill would) in the first step after the k-th update
            return (stop_after_updates is None
                    or self.model.num_timesteps <= stop_after_updates * run.config.rollout())

        def _on_training_end(self) -> None:
            self.bar.close()

    return Loop()


# ----------------------------------------------------------------------------- setup
def _logger(out: Path) -> Any:
    """SB3's logger: TensorBoard into out/tb when tensorboard is installed, else silent."""
    import importlib.util

    from stable_baselines3.common.logger import Logger, make_output_format

    if importlib.util.find_spec("tensorboard") is None:
        return Logger(folder=None, output_formats=[])
    return Logger(folder=str(out / "tb"),
                  output_formats=[make_output_format("tensorboard", str(out / "tb"))])


def make_model(config: TrainConfig, env: Any) -> Any:
    """A fresh SB3 PPO with the configuration's hyper-parameters on ``env``."""
    import torch
    from stable_baselines3 import PPO

    p = config.ppo
    act = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[p.activation]
    arch = [int(w) for w in p.net_arch]
    return PPO("MlpPolicy", env, learning_rate=p.learning_rate, n_steps=p.n_steps,
               batch_size=p.batch_size, n_epochs=p.n_epochs, gamma=p.gamma,
               gae_lambda=p.gae_lambda, clip_range=p.clip_range, ent_coef=p.ent_coef,
               vf_coef=p.vf_coef, max_grad_norm=p.max_grad_norm, seed=config.seed,
               device="cpu", verbose=0,
               policy_kwargs={"net_arch": {"pi": arch, "vf": list(arch)}, "activation_fn": act})


def make_envs(config: TrainConfig) -> tuple[Any, Any, Any]:
    """(the env PPO steps, the sharded env under it, VecNormalize or None)."""
    from grdf.rl.sb3_vec import ShardedVecEnv

    sharded = ShardedVecEnv(config.blocks(), workers=config.workers)
    if not config.normalize:
        return sharded, sharded, None
    from stable_baselines3.common.vec_env import VecNormalize

    vn = VecNormalize(sharded, gamma=config.ppo.gamma)
    return vn, sharded, vn


def _check_out(config: TrainConfig, out: Path) -> dict[str, Any]:
    """Refuse an ``out`` that holds a run of another configuration (or a damaged one);
    this run's config.json, to write once everything saved there has been read."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "config.json"
    want = {"identity": config.identity(), "config": json.loads(json.dumps(
        dataclasses.asdict(config)))}
    if path.is_file():
        have = read_run_config(path, "identity", "a grdf train run")
        if have.get("identity") != want["identity"]:
            diff = differing_fields(have.get("identity"), want["identity"]) or ["its layout"]
            raise ConfigError("out", str(out), "an empty directory or one holding a run of "
                              "the same configuration (steps and workers may differ; this "
                              f"one differs in {fields_phrase(diff)})")
    elif (out / CHECKPOINT).is_file():
        raise no_config_beside(out / CHECKPOINT, "config.json", "it trained")
    return want


def _resume(config: TrainConfig, ckpt: Checkpoint, env: Any, sharded: Any,
            vec_normalize: Any) -> Any:
    """The model of ``ckpt`` on freshly made envs brought back to the checkpoint's state."""
    from stable_baselines3 import PPO

    model = PPO.load(io.BytesIO(ckpt.model_zip), env=env, device="cpu", force_reset=False)
    obs = sharded.set_state(ckpt.envs)  # replay; raises if an env does not come back
    if vec_normalize is not None:
        v = ckpt.vec_normalize
        assert v is not None, "a normalising run's checkpoint holds its statistics"
        vec_normalize.obs_rms, vec_normalize.ret_rms = v["obs_rms"], v["ret_rms"]
        vec_normalize.returns = v["returns"].copy()
        vec_normalize.old_obs = obs
    restore_rng_states(ckpt.rng)
    return model


# ----------------------------------------------------------------------------- train
def train(config: TrainConfig, out: str | Path, *, progress: bool = True,
          command: str | None = None, stop_after_updates: int | None = None) -> TrainResult:
    """Train (or resume training) PPO on ``config`` into ``out`` (see the module doc).
    ``stop_after_updates`` stops the run as a kill would, after that many updates."""
    out = Path(out)
    with hold_run_dir(out):
        return _train_held(config, out, progress, command, stop_after_updates)


def _train_held(config: TrainConfig, out: Path, progress: bool, command: str | None,
                stop_after_updates: int | None) -> TrainResult:
    """:func:`train` while it holds ``out``'s lock."""
    import torch

    # everything saved in out is read and checked before anything there changes
    want = _check_out(config, out)
    ckpt = load_checkpoint(out / CHECKPOINT)
    rows = saved_rows(out / LOG, None if ckpt is None else ckpt.log_rows)
    write_run_config(out / "config.json", want)
    threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)
    env, sharded, vn = make_envs(config)
    try:
        model = make_model(config, env) if ckpt is None else _resume(config, ckpt, env,
                                                                     sharded, vn)
        model.set_logger(_logger(out))
        run = Run(config, out, sharded, vn, ckpt, rows)
        total = -(-config.steps // config.rollout()) * config.rollout()
        if model.num_timesteps < total:
            model.learn(total_timesteps=total - int(model.num_timesteps),
                        callback=_make_callback(run, total, progress, stop_after_updates),
                        reset_num_timesteps=ckpt is None)
        finished = model.num_timesteps >= total
        policy = None
        if finished:
            run.boundary(model, final=True)
            policy = _finish(config, out, model, vn, command)
        return TrainResult(out, int(model.num_timesteps),
                           int(model.num_timesteps) // config.rollout(), finished,
                           None if ckpt is None else ckpt.timesteps, run.wall(), policy)
    finally:
        env.close()
        torch.set_num_threads(threads)


def _finish(config: TrainConfig, out: Path, model: Any, vec_normalize: Any,
            command: str | None) -> Path:
    """Save the SB3 model, export the NumPy policy, draw the learning curve."""
    from grdf.rl.curves import plot_learning_curve
    from grdf.rl.export import export_sb3_policy, provenance

    with replacing(out / "model.zip") as tmp:
        model.save(tmp)
    if vec_normalize is not None:
        with replacing(out / "vec_normalize.pkl") as tmp:
            vec_normalize.save(str(tmp))
    task = config.task
    described = [task.describe(kw) for kw in config.scenario_kwargs()]
    meta = {"method": task.name, "env_id": task.env_id, "scenarios": list(config.scenarios),
            "env_config": {s: d["env_config"] for s, d in zip(config.scenarios, described)},
            "observation_layout": described[0]["observation_layout"],
            "training": {**provenance(command or f"grdf.rl.train.train({config!r})"),
                         "timesteps": int(model.num_timesteps),
                         "config": json.loads(json.dumps(dataclasses.asdict(config)))}}
    npz, _ = export_sb3_policy(model, out / "policy", metadata=meta,
                               vec_normalize=vec_normalize)
    plot_learning_curve(out / LOG, out / "learning_curve.png",
                        f"PPO on {task.name} ({', '.join(config.scenarios)})")
    return npz

