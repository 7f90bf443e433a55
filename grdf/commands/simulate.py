"""``grdf simulate``: run one episode, summarise it, draw it."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING, Any

import numpy as np

from grdf.baselines.registry import POLICY_HELP, is_method, method_names, missing_policy
from grdf.cliargs import (
    add_duration_option,
    distinct_outputs,
    name,
    out_file,
    prepare_out_file,
    real,
    reals,
    seed,
)
from grdf.errors import ConfigError
from grdf.sim.config import SCENARIOS, SimConfig

if TYPE_CHECKING:
    from grdf.sim.episode import EpisodeLog

IMAGE = (".png", ".pdf", ".svg")  # formats matplotlib writes without extra packages


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``grdf simulate`` to the subcommands."""
    s = sub.add_parser("simulate", help="run one episode and summarise it",
                       description="Run one seeded episode of a scenario with one method, "
                       "print its summary and optionally draw it.")
    s.add_argument("--scenario", default="cut-in", choices=SCENARIOS,
                   help="the traffic scenario (cut-in: Case 1, hard-brake: Case 2)")
    s.add_argument("--method", default="keep-lane",
                   type=name(method_names(), is_method, POLICY_HELP, missing_policy),
                   help=f"the method driving the platoon: {', '.join(method_names())}; or "
                   f"{POLICY_HELP}")
    s.add_argument("--seed", type=seed, default=0, help="[-] the episode's seed")
    add_duration_option(s)
    s.add_argument("--png", type=out_file(".png"), default=None,
                   help="write a top-down snapshot to this .png file")
    s.add_argument("--png-time", type=real(0.0), default=None,
                   help="[s] time of the snapshot, within the episode (default: its middle)")
    s.add_argument("--slices", type=out_file(*IMAGE), default=None,
                   help="write the scenario slices (stacked snapshots) to this .png, .pdf "
                   "or .svg file")
    s.add_argument("--slice-times", type=reals(0.0), default=None, metavar="T1,T2,...",
                   help="[s] the times of the --slices, within the episode (default: 5 evenly "
                   "spaced, the first cut-in, hard brake and collision, and the first time "
                   "the method asked for another configuration)")
    s.add_argument("--gif", type=out_file(".gif"), default=None,
                   help="write an animated GIF of the episode to this file")
    s.add_argument("--trajectories", type=out_file(".csv"), default=None,
                   help="write every vehicle's state at every step to this .csv file (as "
                   "SUMO's FCD output; columns: grdf.sim.trajectories)")
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the episode and write what was asked."""
    from grdf.baselines.registry import make_controller
    from grdf.sim.episode import run_episode, summarise
    from grdf.sim.scenarios import scenario_for
    from grdf.sim.simulator import Simulator
    from grdf.viz.episode import keep_configurations

    cfg = scenario_for(args.scenario, args.duration)
    check_times(args, cfg.duration)
    outputs = {"--png": args.png, "--slices": args.slices, "--gif": args.gif,
               "--trajectories": args.trajectories}
    distinct_outputs(outputs)
    for option, path in outputs.items():
        if path is not None:
            prepare_out_file(path, option)
    sim = Simulator(cfg)
    controller = make_controller(args.method, cfg)
    log = keep_configurations(run_episode(sim, controller, seed=args.seed), controller)
    print_summary(summarise(log), cfg.scenario, args)
    aggressive = sim.v.style == 2
    if args.png:
        write_snapshot(args, cfg, log, aggressive)
    if args.slices:
        from grdf.viz.episode import scenario_slices_png

        times = None if args.slice_times is None else np.array(args.slice_times)
        path = scenario_slices_png(args.slices, cfg.road, log, times, aggressive=aggressive)
        print(f"scenario slices written to {path}")
    if args.gif:
        write_gif(args.gif, cfg, log, aggressive)
    if args.trajectories:
        from grdf.sim.trajectories import write_trajectories

        styles = [st.name for st in cfg.traffic.styles]
        print(f"trajectories written to {write_trajectories(args.trajectories, log, styles)}")
    return 0


def check_times(args: argparse.Namespace, duration: float) -> None:
    """Refuse --png-time and --slice-times outside the episode or without their figure."""
    if args.png_time is not None and args.png_time > duration:
        raise ConfigError("--png-time", args.png_time, f"a time in [0, {duration:g}] s "
                          "(the episode's duration)")
    if args.png_time is not None and args.png is None:
        raise ConfigError("--png-time", args.png_time, "only together with --png")
    if args.slice_times is not None and args.slice_times[-1] > duration:
        raise ConfigError("--slice-times", ",".join(f"{t:g}" for t in args.slice_times),
                          f"times in [0, {duration:g}] s (the episode's duration)")
    if args.slice_times is not None and args.slices is None:
        raise ConfigError("--slice-times", ",".join(f"{t:g}" for t in args.slice_times),
                          "only together with --slices")


def print_summary(summary: dict[str, Any], scenario: str, args: argparse.Namespace) -> None:
    """The episode's summary, as JSON (--json) or one aligned line per entry."""
    if args.json:
        print(json.dumps(summary, indent=2))
        return
    print(f"scenario {scenario}  seed {args.seed}  controller {summary['controller']}")
    for k, v in summary.items():
        if k in ("seed", "controller"):
            continue
        print(f"  {k:38s} {v:.3f}" if isinstance(v, float) else f"  {k:38s} {v}")


def write_snapshot(args: argparse.Namespace, cfg: SimConfig, log: EpisodeLog,
                   aggressive: np.ndarray) -> None:
    """The --png snapshot at --png-time (default: the episode's middle)."""
    from grdf.viz.snapshot import snapshot_png

    when = log.time[-1] / 2 if args.png_time is None else args.png_time
    t = int(np.argmin(np.abs(log.time - when)))
    frame = {k: v[t] for k, v in log.arrays.items()}
    path = snapshot_png(args.png, cfg.road, frame, log.platoon, aggressive, float(log.time[t]))
    print(f"snapshot at t = {log.time[t]:.1f} s written to {path}")


def write_gif(path: str, cfg: SimConfig, log: EpisodeLog, aggressive: np.ndarray) -> None:
    """The --gif animation, saying so when the frame limit thinned its frames."""
    from grdf.viz.episode import GIF_FPS, MAX_GIF_FRAMES, animation_gif, gif_stride

    written = animation_gif(path, cfg.road, log, aggressive, GIF_FPS)
    stride = gif_stride(log.time, GIF_FPS)
    unlimited = gif_stride(log.time, GIF_FPS, log.time.size)
    print(f"animation written to {written}" + (
        f" (a frame every {stride} steps instead of {unlimited}: a GIF holds at most "
        f"{MAX_GIF_FRAMES} frames)" if stride > unlimited else ""))
