"""``grdf evaluate``: compare methods over many seeded episodes, resumably."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from grdf.baselines.registry import POLICY_HELP, is_method, method_names, missing_policy
from grdf.cliargs import (
    add_duration_option,
    integer,
    names,
    out_dir,
    prepare_out_dir,
    seed,
    text,
)
from grdf.eval.runner import BACKENDS, MAX_EPISODES, MAX_WORKERS
from grdf.run_files import write_text_replacing
from grdf.sim.config import SCENARIOS

DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))  # [-] this project's 2-core machine


def add_run_options(p: argparse.ArgumentParser, *, episodes: int, out: str) -> None:
    """Options every multi-episode command shares: episodes, seed, workers, out, quiet."""
    p.add_argument("--episodes", type=integer(1, MAX_EPISODES), default=episodes,
                   help=f"[-] seeded episodes per method, 1..{MAX_EPISODES}")
    p.add_argument("--seed", type=seed, default=0,
                   help="[-] base seed: episode k uses seed + k, the same for every method")
    p.add_argument("--workers", type=integer(1, MAX_WORKERS), default=DEFAULT_WORKERS,
                   help=f"[-] worker processes, 1..{MAX_WORKERS} (results do not depend on it)")
    p.add_argument("--out", type=out_dir, default=Path(out),
                   help="output directory; rerunning the same command resumes there")
    p.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: this machine's processes; ray: Ray tasks (.[cluster] extra)")
    p.add_argument("--address", type=text, default=None,
                   help="Ray cluster address for --backend ray (default: $RAY_ADDRESS, or a "
                   "local Ray of --workers CPUs)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def check_backend(args: argparse.Namespace) -> None:
    """--address only with --backend ray, and Ray installed for it."""
    from grdf.errors import ConfigError
    from grdf.eval.ray_backend import check_ray

    if args.address is not None and args.backend != "ray":
        raise ConfigError("--address", args.address, "only together with --backend ray")
    if args.backend == "ray":
        check_ray(args.address)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``grdf evaluate`` to the subcommands."""
    known = method_names()
    e = sub.add_parser("evaluate", help="compare methods over many seeded episodes",
                       description="Run every method on the same seeded episodes of one "
                       "scenario, in parallel and resumably, and write the table of the "
                       "paper's metrics (95 % intervals), summary.json and the plots.")
    e.add_argument("--scenario", default="cut-in", choices=SCENARIOS,
                   help="the traffic scenario (cut-in: Case 1, hard-brake: Case 2)")
    e.add_argument("--method", type=names(known, is_method, POLICY_HELP, missing_policy),
                   default=("siplc", "suplc", "keep-lane"),
                   help=f"comma-separated methods, each once, out of: {', '.join(known)}; "
                   f"or {POLICY_HELP} (default: siplc,suplc,keep-lane)")
    add_run_options(e, episodes=10, out="runs/eval")
    add_duration_option(e)
    e.set_defaults(run=run)


def write_results(out: Path, records: list[dict[str, Any]], methods: list[str],
                  scenario: str) -> tuple[str, list[Path]]:
    """Write summary.json, table.md and the plots; return the table and the plot paths."""
    from grdf.eval.report import format_table, plot_distributions, summarise_records, write_json

    summary = summarise_records(records, methods, scenario)
    write_json(out / "summary.json", summary)
    table = format_table(summary, methods)
    write_text_replacing(out / "table.md", table + "\n")
    return table, plot_distributions(records, methods, out, scenario)


def run(args: argparse.Namespace) -> int:
    """Run (or resume) the evaluation and print the table."""
    from grdf.eval.runner import evaluate
    from grdf.sim.scenarios import scenario_for

    check_backend(args)
    methods = list(args.method)
    cfg = scenario_for(args.scenario, args.duration)
    out = prepare_out_dir(args.out, "--out")
    records = evaluate(cfg, methods, args.episodes, args.seed, args.workers, out,
                       progress=not args.quiet, backend=args.backend, address=args.address)
    table, plots = write_results(out, records, methods, cfg.scenario)
    print(f"scenario {cfg.scenario}: estimate and 95 % interval over episodes (paper value "
          "where it has one)")
    print(table)
    print(f"results in {out}: episodes.jsonl, summary.json, table.md, config.json, "
          + ", ".join(p.name for p in plots))
    return 0
