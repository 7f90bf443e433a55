"""``grdf reproduce``: both of the paper's cases, every method, REPORT.md and report.html."""

from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path
from typing import Any

from grdf.cliargs import add_duration_option, names
from grdf.commands.evaluate import (
    add_run_options,
    check_backend,
    write_results,
)
from grdf.eval.reproduce import CASES, SLICE_METHODS
from grdf.run_files import hold_run_dir, write_text_replacing
from grdf.sim.config import SimConfig


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``grdf reproduce`` to the subcommands."""
    p = sub.add_parser("reproduce", help="the paper's two cases, every claim checked, a report",
                       description="Run Case 1 (cut-in) and Case 2 (hard-brake) for every "
                       "method that exists on the same seeds (resumably, one directory per "
                       "case), then write REPORT.md and a self-contained report.html: the "
                       "paper's tables beside ours, every claim of the paper with its "
                       "direction and a paired test (Holm-corrected), the box and violin "
                       "plots, and the scenario slices and an animation of one documented "
                       "seed.")
    add_case_methods(p)
    add_run_options(p, episodes=100, out="runs/reproduce")
    add_duration_option(p, "the paper's, 40 s; shorter for a quick look")
    p.set_defaults(run=run)


def add_case_methods(p: argparse.ArgumentParser) -> None:
    """``--method``: a subset of the paper's cases' six methods (default: all)."""
    every = tuple(dict.fromkeys(m for c in CASES for m in c.methods))
    p.add_argument("--method", type=names(every), default=every,
                   help=f"comma-separated subset of the cases' methods: {', '.join(every)} "
                   "(default: all; those not in the registry yet are listed as missing)")


def _figures(cfg: SimConfig, case_records: list[dict[str, Any]], base_seed: int, out: Path
             ) -> tuple[list[Path], Path | None, str]:
    """Scenario slices of SiPLC, SuPLC and GRDF (those that exist) in Case 1 and their GIF,
    for the seed of the documented rule; rerun with recording, checked against the digests
    of the saved episodes."""
    from grdf.baselines.registry import make_controller
    from grdf.eval.reproduce import slice_seed
    from grdf.sim.episode import run_episode
    from grdf.sim.simulator import Simulator
    from grdf.viz.episode import comparison_gif, keep_configurations, scenario_slices_png

    seed, why = slice_seed(case_records, base_seed)
    saved = {r["method"]: r["digest"] for r in case_records if r["seed"] == seed}
    logs, aggressive, paths, mismatched = [], [], [], []
    for method in SLICE_METHODS:
        if method not in saved:
            continue
        sim = Simulator(cfg)
        controller = make_controller(method, cfg)
        log = keep_configurations(run_episode(sim, controller, seed), controller)
        if log.digest()[:16] != saved[method]:
            mismatched.append(method)
        logs.append(log)
        aggressive.append(sim.v.style == 2)
        paths.append(scenario_slices_png(out / f"slices_{method}_seed{seed}.png", cfg.road, log,
                                         aggressive=aggressive[-1]))
    gif = comparison_gif(out / f"case1_seed{seed}.gif", cfg.road, logs, aggressive) if logs \
        else None
    note = f"Seed {seed}: {why}."
    if mismatched:
        note += f" The rerun of {', '.join(mismatched)} differs from its saved episode."
    return paths, gif, note


def run(args: argparse.Namespace) -> int:
    """Run (or resume) both cases and write the report."""
    from grdf.cliargs import prepare_out_dir

    check_backend(args)
    out = prepare_out_dir(args.out, "--out")
    with hold_run_dir(out):
        return _run_held(args, out)


def _run_held(args: argparse.Namespace, out: Path) -> int:
    """:func:`run` while it holds ``out``'s lock."""
    from grdf.eval.claims import check_claims, paper_claims
    from grdf.eval.document import to_html, to_markdown
    from grdf.eval.report import summarise_records
    from grdf.eval.reproduce import CaseResult, present_and_missing, report_blocks, verdict_counts
    from grdf.eval.runner import check_state, evaluate
    from grdf.sim.scenarios import scenario_for

    configs = {c.scenario: scenario_for(c.scenario, args.duration) for c in CASES}
    for case in CASES:  # every case's saved state is checked before the first episode runs
        check_state(configs[case.scenario], out / case.scenario)
    t_start = time.perf_counter()
    results, records = [], {}
    for case in CASES:
        present, missing = present_and_missing([m for m in case.methods if m in args.method])
        t0 = time.perf_counter()
        recs = evaluate(configs[case.scenario], present, args.episodes, args.seed, args.workers,
                        out / case.scenario, progress=not args.quiet, backend=args.backend,
                        address=args.address)
        wall = time.perf_counter() - t0
        _, plots = write_results(out / case.scenario, recs, present, case.scenario)
        records[case.scenario] = recs
        results.append(CaseResult(case, present, missing,
                                  summarise_records(recs, present, case.scenario), plots, wall))
    claims = check_claims(paper_claims([c.scenario for c in CASES]), records,
                          {r.case.scenario: r.summary for r in results},
                          {r.case.scenario: r.present for r in results})
    slices, gif, note = _figures(configs[CASES[0].scenario], records[CASES[0].scenario],
                                 args.seed, out / "figures")
    command = (f"grdf reproduce --method {','.join(args.method)} --episodes {args.episodes} "
               f"--seed {args.seed} --workers {args.workers} --out {shlex.quote(str(args.out))} "
               f"--backend {args.backend}"
               + ("" if args.duration is None else f" --duration {args.duration:g}"))
    blocks = report_blocks(results, claims, episodes=args.episodes, seed=args.seed,
                           slices=slices, gif=gif, slice_note=note, command=command)
    write_text_replacing(out / "REPORT.md", to_markdown(blocks, out))
    write_text_replacing(out / "report.html", to_html(blocks, "grdf reproduce"))
    missing = sorted({m for r in results for m in r.missing})
    print(verdict_counts(claims))
    if missing:
        print(f"missing methods (not run): {', '.join(missing)}")
    print(f"wall time {time.perf_counter() - t_start:.0f} s; report in {out / 'REPORT.md'} and "
          f"{out / 'report.html'}")
    return 0
