"""Speed of the whole training loop: env steps per second of SB3 PPO on a grdf env.

The loop is what ``grdf train`` runs: K envs of a :mod:`grdf.rl.tasks` method stepped by
:class:`grdf.rl.sb3_vec.ShardedVecEnv` (one ``SimulatorBatch`` per process); for the
default ``grdf`` that is the whole GRDF loop: the configuration from PPO, the coalition-game
lower layer, the execution layer driving the cars, and stable-baselines3's PPO with the paper's
hyper-parameters sampling actions and updating (rollout of 128 steps per env, 10
epochs of minibatches of 64).  Measured for each ``--workers`` value after one warm-up
rollout, over whole rollouts (their updates included).

Peer, in the same run: SB3 PPO with the same hyper-parameters on highway-env's
``highway-v0`` (its default configuration, one env, policy frequency 1 Hz), over one
rollout and its update.  The ratio of the two rates is printed, and whether the GRDF
loop reaches the target of 280 steps/s (1e6 steps in an hour on this 2-core machine).

``--profile`` profiles (cProfile) one measured run with every env in this process and
prints where the time goes, grouped by package, and the top functions.

    grdf bench train [--method grdf] [--scenario cut-in] [--envs 8]
                     [--workers 1 2] [--rollouts 3] [--peer-steps 128] [--no-peer]
                     [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time
import warnings
from collections import defaultdict
from pathlib import Path
from typing import Any, NamedTuple

from grdf.cliargs import integer, names
from grdf.sim.config import SCENARIOS

TARGET = 280.0  # [steps/s] 1e6 steps in 1 h (issue 11)
GROUPS = (  # (label, substring of the code's file path), first match wins
    ("grdf.planning (lattice planner)", "grdf/planning/"),
    ("grdf.control (execution layer)", "grdf/control/"),
    ("grdf.sim (simulator)", "grdf/sim/"),
    ("grdf.risk (risk field, reward)", "grdf/risk/"),
    ("grdf.rl (env, observation, reward, shards)", "grdf/rl/"),
    ("grdf.game / grdf.pdi", "grdf/game/"),
    ("stable-baselines3", "stable_baselines3/"),
    ("torch", "torch/"),
    ("numpy", "numpy/"),
    ("gymnasium", "gymnasium/"),
    ("scipy", "scipy/"),
)
STAGES = (  # (label, file path substring, function name): inclusive times of the loop's parts
    ("rollout collection (SB3 collect_rollouts)", "on_policy_algorithm.py", "collect_rollouts"),
    ("  env steps (ShardedVecEnv.step_wait)", "grdf/rl/sb3_vec.py", "step_wait"),
    ("    controllers of all envs (driver_commands)", "grdf/rl/env.py", "driver_commands"),
    ("      lower layer (ReorganisingController._decide)", "grdf/control/reorganise.py",
     "_decide"),
    ("      lattice planner, all envs (plan_batch)", "grdf/planning/batch.py", "plan_batch"),
    ("      tracking, all envs (track_together)", "grdf/control/platoon.py", "track_together"),
    ("    simulator (step_episodes)", "grdf/sim/step.py", "step_episodes"),
    ("    observation (observe)", "grdf/rl/observation.py", "observe"),
    ("    reward (platoon_reward)", "grdf/rl/reward.py", "platoon_reward"),
    ("  policy forward (ActorCriticPolicy.forward)", "stable_baselines3/common/policies.py",
     "forward"),
    ("PPO updates (PPO.train)", "stable_baselines3/ppo/ppo.py", "train"),
)


class Rate(NamedTuple):
    """Env steps, wall time and CPU time of a measured stretch of training."""

    steps: int
    seconds: float  # [s] wall
    cpu: tuple[float, ...] = ()  # [s] CPU time of this process, then of each env worker

    @property
    def per_second(self) -> float:
        """[steps/s] wall-clock rate."""
        return self.steps / self.seconds

    @property
    def per_cpu_second(self) -> float:
        """[steps/s] the rate if every process had a core to itself: steps over the busiest
        process's CPU time (an upper bound: it ignores the processes waiting for each other)."""
        busiest = max(self.cpu, default=0.0)
        return self.steps / busiest if busiest > 0 else float("nan")


def cpu_seconds(pid: int) -> float:
    """[s] user + system CPU time of process ``pid`` so far (Linux /proc), NaN elsewhere."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def grdf_loop(config: Any, rollouts: int, profile: cProfile.Profile | None = None) -> Rate:
    """Env steps/s of PPO on ``config``'s envs over ``rollouts`` rollouts after a warm-up one."""
    import torch

    from grdf.rl.train import make_envs, make_model

    threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)
    env, sharded, _ = make_envs(config)
    try:
        model = make_model(config, env)
        model.learn(config.rollout())  # warm-up: first rollout and update
        steps = rollouts * config.rollout()
        pids = [os.getpid()] + [r.process.pid for r in sharded.remotes]
        if profile is not None:
            profile.enable()
        cpu0 = [cpu_seconds(p) for p in pids]
        t = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        dt = time.perf_counter() - t
        cpu = tuple(cpu_seconds(p) - c for p, c in zip(pids, cpu0))
        if profile is not None:
            profile.disable()
        return Rate(steps, dt, cpu)
    finally:
        env.close()
        torch.set_num_threads(threads)


def peer_loop(steps: int, ppo: Any, seed: int = 0) -> Rate:
    """Env steps/s of SB3 PPO (same hyper-parameters) on highway-env's ``highway-v0``."""
    import gymnasium
    import highway_env  # noqa: F401  (registers highway-v0)
    import torch
    from stable_baselines3 import PPO

    arch = list(ppo.net_arch)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gymnasium.make("highway-v0")
        model = PPO("MlpPolicy", env, learning_rate=ppo.learning_rate, n_steps=ppo.n_steps,
                    batch_size=ppo.batch_size, n_epochs=ppo.n_epochs, gamma=ppo.gamma,
                    clip_range=ppo.clip_range, ent_coef=ppo.ent_coef, vf_coef=ppo.vf_coef,
                    seed=seed, device="cpu", policy_kwargs={"net_arch": {"pi": arch, "vf": arch}})
        try:
            model.learn(4)  # warm-up: the first reset and steps
            cpu0 = cpu_seconds(os.getpid())
            t = time.perf_counter()
            model.learn(steps, reset_num_timesteps=False)
            dt = time.perf_counter() - t
            cpu = cpu_seconds(os.getpid()) - cpu0
        finally:
            env.close()
            torch.set_num_threads(threads)
    return Rate(steps, dt, (cpu,))


def breakdown(profile: cProfile.Profile, top: int = 15) -> list[str]:
    """Lines: own time per package group, then the functions with the most own time."""
    stats = pstats.Stats(profile)
    raw: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in raw.values())
    groups: dict[str, float] = defaultdict(float)
    for (path, _, _), v in raw.items():
        label = next((g for g, key in GROUPS if key in path), "other (Python, builtins)")
        groups[label] += v[2]
    lines = [f"  {'own time by package':48s} {'s':>8s} {'share':>7s}"]
    for label, t in sorted(groups.items(), key=lambda kv: -kv[1]):
        lines.append(f"  {label:48s} {t:8.2f} {100 * t / total:6.1f}%")
    lines.append(f"  {'top functions by own time':60s} {'s':>8s} {'calls':>9s}")
    for (path, line, name), v in sorted(raw.items(), key=lambda kv: -kv[1][2])[:top]:
        short = path.split("site-packages/")[-1].split("/grdf/")[-1]
        lines.append(f"  {short + ':' + str(line) + ' ' + name:60.60s} {v[2]:8.2f} {v[1]:9d}")
    lines.append("  inclusive time of the loop's parts (share of the profiled run):")
    for label, key, name in STAGES:
        cum = sum(v[3] for (path, _, fn), v in raw.items() if fn == name and key in path)
        lines.append(f"  {label:52s} {cum:8.2f} s {100 * cum / total:6.1f}%")
    return lines


DESCRIPTION = __doc__


def requirement() -> str | None:
    """None when torch, stable-baselines3 and highway-env (the peer) are installed."""
    import importlib.util

    missing = [m for m in ("torch", "stable_baselines3", "highway_env")
               if importlib.util.find_spec(m) is None]
    if missing:
        return (f"grdf bench train needs {', '.join(missing)}: "
                "pip install -e '.[dev,train]' (torch 2.13.0 CPU, stable-baselines3, highway-env)")
    return None


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    ap.add_argument("--method", default="grdf",
                    help="a grdf.rl.tasks method (default grdf: the whole GRDF loop)")
    ap.add_argument("--scenario", type=names(SCENARIOS), default="cut-in",
                    help="comma-separated scenarios, each once")
    ap.add_argument("--envs", type=integer(1, 1024), default=8, help="[-] K envs, 1..1024")
    ap.add_argument("--workers", type=integer(1, 64), nargs="+", default=[1, 2],
                    help="[-] layouts to time (processes), each 1..64 and at most K")
    ap.add_argument("--rollouts", type=integer(1, 1000), default=3,
                    help="[-] measured rollouts per layout, 1..1000")
    ap.add_argument("--n-steps", type=integer(2, 1 << 20), default=128,
                    help="[-] rollout length per env, 2..1048576")
    ap.add_argument("--batch-size", type=integer(1, 1 << 20), default=64,
                    help="[-] PPO minibatch size, 1..1048576")
    ap.add_argument("--peer-steps", type=integer(1, 100_000), default=128,
                    help="[-] peer env steps measured, 1..100000")
    ap.add_argument("--no-peer", action="store_true", help="skip highway-env")
    ap.add_argument("--profile", action="store_true", help="cProfile one run (1 worker)")


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` with this benchmark's options and run it."""
    ap = argparse.ArgumentParser(prog="grdf bench train", description=DESCRIPTION,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(ap)
    run(ap.parse_args(argv))


def run(args: argparse.Namespace) -> None:
    """Run the benchmark and print its lines."""
    from grdf.errors import ConfigError
    from grdf.rl.train import PPOParams, TrainConfig

    why = requirement()
    if why is not None:
        raise ConfigError("bench", "train", why)
    ppo = PPOParams(n_steps=args.n_steps, batch_size=args.batch_size)
    scenarios = tuple(args.scenario)
    configs = {w: TrainConfig(method=args.method, scenarios=scenarios, envs=args.envs,
                              workers=w, ppo=ppo) for w in args.workers}
    first = next(iter(configs.values()))
    print(f"load average before: {', '.join(f'{x:.2f}' for x in os.getloadavg())} "
          f"on {os.cpu_count()} cores")
    print(f"training loop: SB3 PPO on {first.task.env_id} ({args.method}, "
          f"{', '.join(scenarios)}), K = {args.envs} envs, rollout {ppo.n_steps} x K, "
          f"{ppo.n_epochs} epochs of {ppo.batch_size}, MLP {list(ppo.net_arch)}")
    measured = {}
    for w, cfg in configs.items():
        r = grdf_loop(cfg, args.rollouts)
        measured[w] = r
        cpu = ", ".join(f"{c:.3f}" for c in r.cpu)
        print(f"  {args.method}, {w} process(es): {r.steps} env steps in {r.seconds:.3f} s: "
              f"{r.per_second:.1f} steps/s (CPU s per process: {cpu}; "
              f"{r.per_cpu_second:.1f} steps/s with a core each)")
    best_w = max(measured, key=lambda w: measured[w].per_second)
    best, cpu_best = measured[best_w].per_second, measured[best_w].per_cpu_second
    print(f"  target {TARGET:.0f} steps/s: {'met' if best >= TARGET else 'not met'} "
          f"({best:.1f} wall with {best_w} process(es); {cpu_best:.1f} with a core each)")
    if not args.no_peer:
        p = peer_loop(args.peer_steps, ppo)
        print(f"  peer, SB3 PPO on highway-env highway-v0 (1 env): {p.steps} env steps in "
              f"{p.seconds:.3f} s: {p.per_second:.2f} steps/s (CPU {p.cpu[0]:.3f} s; "
              f"{p.per_cpu_second:.2f} steps/s with a core)")
        for w, r in measured.items():
            print(f"  {args.method} ({w} process(es)) / peer = {r.per_second / p.per_second:.1f}x wall, "
                  f"{r.per_cpu_second / p.per_cpu_second:.1f}x with a core each")
    if args.profile:
        prof = cProfile.Profile()
        cfg = TrainConfig(method=args.method, scenarios=scenarios, envs=args.envs, workers=1,
                          ppo=ppo)
        r = grdf_loop(cfg, args.rollouts, prof)
        print(f"profile of one run, 1 process ({r.per_second:.1f} steps/s under cProfile):")
        print("\n".join(breakdown(prof)))
