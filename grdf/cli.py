"""Command line: ``grdf simulate`` (and, as they land, evaluate / bench / train)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence

import numpy as np

from grdf.errors import ConfigError


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Print one line and exit 2."""
        print(f"grdf: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from grdf.baselines.registry import make_controller
    from grdf.sim.episode import run_episode, summarise
    from grdf.sim.scenarios import scenario_config
    from grdf.sim.simulator import Simulator

    overrides = {}
    if args.duration is not None:
        overrides["duration"] = args.duration
    cfg = scenario_config(args.scenario, **overrides)
    sim = Simulator(cfg)
    log = run_episode(sim, make_controller(args.method, cfg), seed=args.seed)
    summary = summarise(log)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"scenario {cfg.scenario}  seed {args.seed}  controller {summary['controller']}")
        for k, v in summary.items():
            if k in ("seed", "controller"):
                continue
            print(f"  {k:38s} {v:.3f}" if isinstance(v, float) else f"  {k:38s} {v}")
    if args.png:
        from grdf.viz.snapshot import snapshot_png

        t = int(np.argmin(np.abs(log.time - (args.png_time if args.png_time is not None
                                               else log.time[-1] / 2))))
        frame = {k: v[t] for k, v in log.arrays.items()}
        aggressive = sim.v.style == 2
        path = snapshot_png(args.png, cfg.road, frame, log.platoon, aggressive, float(log.time[t]))
        print(f"snapshot at t = {log.time[t]:.1f} s written to {path}")
    if args.slices:
        from grdf.viz.episode import scenario_slices_png

        print(f"scenario slices written to "
              f"{scenario_slices_png(args.slices, cfg.road, log, aggressive=sim.v.style == 2)}")
    if args.gif:
        from grdf.viz.episode import animation_gif

        print(f"animation written to {animation_gif(args.gif, cfg.road, log, sim.v.style == 2)}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from grdf.eval.report import format_table, plot_distributions, summarise_records
    from grdf.eval.runner import check_methods, evaluate
    from grdf.sim.scenarios import scenario_config

    methods = [m.strip() for m in args.method.split(",") if m.strip()]
    check_methods(methods)
    overrides = {} if args.duration is None else {"duration": args.duration}
    cfg = scenario_config(args.scenario, **overrides)
    out = Path(args.out)
    records = evaluate(cfg, methods, args.episodes, args.seed, args.workers, out,
                       progress=not args.quiet)
    summary = summarise_records(records, methods, cfg.scenario)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    table = format_table(summary, methods)
    (out / "table.md").write_text(table + "\n")
    plots = plot_distributions(records, methods, out, cfg.scenario)
    print(f"scenario {cfg.scenario}: mean ± 95 % CI over episodes (paper value where it has one)")
    print(table)
    print(f"results in {out}: episodes.jsonl, summary.json, table.md, config.json, "
          + ", ".join(p.name for p in plots))
    return 0


def _cmd_bench(args: argparse.Namespace, rest: list[str]) -> int:
    import importlib

    names = ["sim", "planner", "pdi"] if args.which == "all" else [args.which]
    for name in names:
        mod = importlib.import_module(f"grdf.bench.{name}")
        print(f"== grdf bench {name} ==")
        mod.main(rest)
    return 0


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{v} is not allowed: an integer >= 1")
    return v


def build_parser() -> argparse.ArgumentParser:
    """The ``grdf`` argument parser."""
    p = _Parser(prog="grdf", description="GRDF multi-lane platoon reorganisation")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("simulate", help="run one episode and summarise it")
    s.add_argument("--scenario", default="cut-in", help="cut-in, hard-brake or free")
    s.add_argument("--method", default="keep-lane",
                   help="keep-lane, reference, siplc or suplc (see grdf.baselines.registry)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--duration", type=float, default=None, help="[s] episode length")
    s.add_argument("--png", default=None, help="write a top-down snapshot to this PNG file")
    s.add_argument("--png-time", type=float, default=None, help="[s] time of the snapshot")
    s.add_argument("--slices", default=None, help="write scenario slices (stacked snapshots) PNG")
    s.add_argument("--gif", default=None, help="write an animated GIF of the episode")
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.set_defaults(func=_cmd_simulate)
    e = sub.add_parser("evaluate", help="compare methods over many seeded episodes")
    e.add_argument("--scenario", default="cut-in", help="cut-in, hard-brake or free")
    e.add_argument("--method", default="siplc,suplc,keep-lane",
                   help="comma-separated method names (see grdf.baselines.registry)")
    e.add_argument("--episodes", type=_positive_int, default=10)
    e.add_argument("--seed", type=int, default=0, help="episode k uses seed + k")
    e.add_argument("--workers", type=_positive_int, default=max(1, min(2, os.cpu_count() or 1)))
    e.add_argument("--out", default="runs/eval", help="output directory (resumes if present)")
    e.add_argument("--duration", type=float, default=None, help="[s] episode length")
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    e.set_defaults(func=_cmd_evaluate)
    from grdf.rl.train_cli import add_parser as add_train_parser
    add_train_parser(sub)
    b = sub.add_parser("bench", help="speed benchmarks, as ratios against a peer in the same run",
                       description="Extra arguments are passed to the benchmark (see --help of "
                       "benchmarks/*.py).")
    b.add_argument("which", nargs="?", default="all",
                   choices=["all", "sim", "planner", "pdi", "train"])
    b.set_defaults(func=_cmd_bench)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``grdf`` command."""
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if rest and args.command != "bench":
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    try:
        if args.command == "bench":
            return _cmd_bench(args, rest)
        return int(args.func(args))
    except ConfigError as exc:
        print(f"grdf: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
