"""``grdf sweep``: the cases over platoon size, lanes, cut-in pressure and braking severity."""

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
from grdf.commands.reproduce import add_case_methods
from grdf.eval.sweep import SWEEP_NAMES, SWEEPS
from grdf.run_files import hold_run_dir, write_text_replacing
from grdf.sim.config import SimConfig


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``grdf sweep`` to the subcommands."""
    p = sub.add_parser("sweep", help="the cases over platoon size, lanes, cut-in pressure and "
                       "braking severity, as figures with 95 %% bands",
                       description="Beyond the paper's 3 vehicles on 3 lanes: every point of "
                       "every sweep is one resumable grdf evaluate run (same seeds for every "
                       "method); writes one figure per sweep and case (metric against the "
                       "parameter, one line per method, 95 % bands) and SWEEP.md. Sweeps: "
                       + "; ".join(f"{s.name}: {s.label} in {', '.join(f'{v:g}' for v in s.values)}"
                                   f" ({', '.join(s.scenarios)})" for s in SWEEPS))
    p.add_argument("--sweep", type=names(SWEEP_NAMES), default=SWEEP_NAMES,
                   help=f"comma-separated sweeps out of {', '.join(SWEEP_NAMES)} (default: all)")
    add_case_methods(p)
    add_run_options(p, episodes=20, out="runs/sweep")
    add_duration_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run (or resume) every point of the chosen sweeps, then write figures and SWEEP.md."""
    from grdf.cliargs import prepare_out_dir

    check_backend(args)
    out = prepare_out_dir(args.out, "--out")
    with hold_run_dir(out):
        return _run_held(args, out)


def _run_held(args: argparse.Namespace, out: Path) -> int:
    """:func:`run` while it holds ``out``'s lock."""
    from grdf.eval.document import Block, Heading, Image, Para, to_html, to_markdown
    from grdf.eval.report import summarise_records
    from grdf.eval.reproduce import present_and_missing
    from grdf.eval.runner import check_state
    from grdf.eval.sweep import (
        Point,
        not_run_note,
        plot_sweep,
        point_dir,
        runnable_methods,
        sweep_table,
    )
    from grdf.sim.scenarios import scenario_for

    present, missing = present_and_missing(list(args.method))
    chosen = [s for s in SWEEPS if s.name in args.sweep]
    plan = [(s, sc, v, s.apply(scenario_for(sc, args.duration), v))
            for s in chosen for sc in s.scenarios for v in s.values]
    for s, sc, v, cfg in plan:  # every point's saved state, before the first episode
        check_state(cfg, point_dir(out, s, sc, v))
    t0 = time.perf_counter()
    blocks: list[Block] = [
        Heading(1, "grdf sweep"),
        Para(f"`grdf sweep --sweep {','.join(args.sweep)} --method {','.join(args.method)} "
             f"--episodes {args.episodes} --seed {args.seed} --out {shlex.quote(str(args.out))}`"
             f": {args.episodes} episodes per method and point, the same seeds everywhere. "
             "Cells: estimate and 95 % interval (Wilson for rates, Student t for means)."
             + (f" Missing methods (not run): {', '.join(missing)}." if missing else ""))]
    for s in chosen:
        for sc in s.scenarios:
            points, skipped = [], {}
            for _, _, v, cfg in [p for p in plan if p[0] is s and p[1] == sc]:
                able, skipped[v] = runnable_methods(present, cfg)
                recs = _evaluate_point(args, cfg, able, point_dir(out, s, sc, v), sc)
                points.append(Point(v, summarise_records(recs, present, sc)))
            fig = plot_sweep(s, sc, points, present, out / f"sweep_{s.name}_{sc}.png")
            note = not_run_note(s, sc, skipped)
            blocks += [Heading(2, f"{sc}: {s.label}"), Image(fig, fig.stem.replace("_", " ")),
                       *([Para(note)] if note else []), sweep_table(points, present)]
    write_text_replacing(out / "SWEEP.md", to_markdown(blocks, out))
    write_text_replacing(out / "sweep.html", to_html(blocks, "grdf sweep"))
    print(f"wall time {time.perf_counter() - t0:.0f} s; figures and tables in {out / 'SWEEP.md'}"
          f" and {out / 'sweep.html'}")
    return 0


def _evaluate_point(args: argparse.Namespace, cfg: SimConfig, methods: list[str], d: Path,
                    scenario: str) -> list[dict[str, Any]]:
    """Run (or resume) one point's evaluation of ``methods`` (none: nothing runs) and write
    its tables; its records."""
    from grdf.eval.runner import evaluate

    if not methods:
        return []
    recs = evaluate(cfg, methods, args.episodes, args.seed, args.workers, d,
                    progress=not args.quiet, backend=args.backend, address=args.address)
    write_results(d, recs, methods, scenario)
    return recs
