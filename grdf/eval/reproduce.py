"""The paper's two cases, run for every method that exists, and the report's contents.

Case 1 (``cut-in``) compares SiPLC, SuPLC and GRDF in the paper, Case 2 (``hard-brake``)
RRL, GRDF and GRDF-GT; both are run here with all six methods (the paper's three first,
then the others), on the same seeds for every method, through
:func:`grdf.eval.runner.evaluate` (resumable, one directory per case).  A method not in
the registry yet is listed as missing, its columns and claims marked so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

from grdf.baselines.registry import make_controller, method_names
from grdf.errors import ConfigError
from grdf.eval.claims import ALPHA, ClaimResult
from grdf.eval.document import Block, Heading, Image, Para, Table
from grdf.eval.paper import PAPER
from grdf.eval.report import LABELS, ROWS, format_cell, table_rows
from grdf.sim.scenarios import scenario_config


class Case(NamedTuple):
    """One of the paper's two experiments."""

    title: str
    scenario: str
    paper_methods: tuple[str, ...]  # the paper's table, in its order
    extra_methods: tuple[str, ...]  # also run here

    @property
    def methods(self) -> tuple[str, ...]:
        """Every method of the case, the paper's first."""
        return self.paper_methods + self.extra_methods


CASES = (
    Case("Case 1: lateral risk, cut-ins at a ramp merge", "cut-in",
         ("siplc", "suplc", "grdf"), ("keep-lane", "rrl", "grdf-gt")),
    Case("Case 2: longitudinal risk, hard braking ahead", "hard-brake",
         ("rrl", "grdf", "grdf-gt"), ("siplc", "suplc", "keep-lane")),
)
SLICE_METHODS = ("siplc", "suplc", "grdf")  # the paper's scenario-slice figure (Case 1)
SEED_RULE = ("the first seed in which both SiPLC and SuPLC collide and GRDF does not; else "
             "the first in which one of them collides and GRDF does not; else the base seed "
             "(without GRDF: the first seed in which both baselines collide, else one, else the "
             "base seed)")


def available(method: str) -> bool:
    """The registry has ``method`` and can build it (a trained method needs its policy)."""
    if method not in method_names():
        return False
    try:
        make_controller(method, scenario_config("free"))
    except ConfigError:
        return False
    return True


def present_and_missing(methods: Sequence[str]) -> tuple[list[str], list[str]]:
    """The methods that can run, and those that cannot (not in the registry, or no policy)."""
    ok = {m: available(m) for m in methods}
    return [m for m in methods if ok[m]], [m for m in methods if not ok[m]]


def slice_seed(records: Sequence[dict[str, Any]], base_seed: int) -> tuple[int, str]:
    """The seed of the scenario-slice figure by :data:`SEED_RULE`, and why it was chosen."""
    col = {(r["method"], int(r["seed"])): bool(r["collision"]) for r in records}
    seeds = sorted({s for _, s in col})
    have_grdf = any(m == "grdf" for m, _ in col)

    def crashes(m: str, s: int) -> bool:
        return col.get((m, s), False)

    def fine(s: int) -> bool:
        return not have_grdf or ((("grdf", s) in col) and not crashes("grdf", s))

    for need, why in ((all, "both SiPLC and SuPLC collide"), (any, "SiPLC or SuPLC collides")):
        for s in seeds:
            if need(crashes(m, s) for m in ("siplc", "suplc")) and fine(s):
                return s, why + (" and GRDF does not" if have_grdf else "")
    return base_seed, "no seed matched the rule: the base seed"


def _fmt(x: float | None, digits: int = 3) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def paper_table(case: Case, summary: dict[str, dict[str, dict[str, Any]]],
                missing: Sequence[str]) -> Table:
    """The paper's table of a case with ours beside each of its values (95 % intervals)."""
    metrics = [r.key for r in ROWS if any(r.key in PAPER[case.scenario][m]
                                          for m in case.paper_methods)]
    rows = []
    for k in metrics:
        cells = [LABELS[k]]
        for m in case.paper_methods:
            paper = PAPER[case.scenario][m].get(k)
            cells.append("–" if paper is None else f"{paper:g}")
            if m in summary:
                cells.append(format_cell({**summary[m][k], "paper": None}))
            else:
                cells.append("missing" if m in missing else "not selected")
        rows.append(cells)
    header = ["metric"] + [f"{m} {who}" for m in case.paper_methods for who in ("paper", "ours")]
    return Table(header, rows)


def claims_table(results: Sequence[ClaimResult]) -> Table:
    """One row per claim of the paper: its numbers, ours, direction, test, p, Holm's p."""
    rows = []
    for r in results:
        c = r.claim
        test = "–" if r.test is None else r.test.name
        note = "" if r.test is None or not r.test.note else f" ({r.test.note})"
        rows.append([c.scenario, c.text(), f"{c.paper_a:g} vs {c.paper_b:g}",
                     f"{_fmt(r.ours_a)} vs {_fmt(r.ours_b)}",
                     {True: "yes", False: "no", None: "–"}[r.holds], test + note,
                     "–" if r.test is None else _fmt(r.test.p, 4), _fmt(r.p_holm, 4), r.verdict])
    return Table(["case", "claim (paper's direction)", "paper", "ours", "direction holds",
                  "test (two-sided)", "p", "p (Holm)", "verdict"], rows)


def verdict_counts(results: Sequence[ClaimResult]) -> str:
    """'k of n claims ...' summary line."""
    run = [r for r in results if r.test is not None]
    holds = sum(bool(r.holds) for r in run)
    sig = sum(bool(r.holds) and r.p_holm is not None and r.p_holm < ALPHA for r in run)
    rev = sum(r.holds is False and r.p_holm is not None and r.p_holm < ALPHA for r in run)
    return (f"Of the paper's {len(results)} claims, {len(run)} could be checked (both methods "
            f"exist): the direction holds in {holds}, significantly (Holm, family-wise "
            f"α = {ALPHA:g}) in {sig}; {rev} {'is' if rev == 1 else 'are'} significantly reversed.")


class CaseResult(NamedTuple):
    """What one case produced."""

    case: Case
    present: list[str]
    missing: list[str]
    summary: dict[str, dict[str, dict[str, Any]]]
    plots: list[Path]
    wall: float  # [s] run time of this invocation


def report_blocks(cases: Sequence[CaseResult], results: Sequence[ClaimResult], *,
                  episodes: int, seed: int, slices: Sequence[Path], gif: Path | None,
                  slice_note: str, command: str) -> list[Block]:
    """The whole report: per case the paper's table beside ours and all methods, then every
    claim with its test, then the figures."""
    blocks: list[Block] = [
        Heading(1, "grdf reproduce: the paper's results beside ours"),
        Para(f"`{command}`: {episodes} episodes per method and case, seeds {seed}–"
             f"{seed + episodes - 1}, the same seeds for every method (paired). Estimates "
             "with 95 % intervals: Student t for means over episodes, Wilson for shares "
             "(collision over episodes, formation success over the pooled splits)."),
    ]
    missing = sorted({m for c in cases for m in c.missing})
    if missing:
        blocks.append(Para(f"**Missing methods** (not in the registry yet, so not run): "
                           f"{', '.join(missing)}. Their columns say so and their claims are "
                           "listed as not run."))
    for c in cases:
        blocks += [Heading(2, c.case.title),
                   Para(f"Scenario `{c.case.scenario}`; ran {', '.join(c.present)} "
                        f"({c.wall:.0f} s in this invocation)."),
                   Heading(3, "The paper's table, paper | ours"),
                   paper_table(c.case, c.summary, c.missing),
                   Heading(3, "Every method, every metric"),
                   Table(*table_rows(c.summary, c.present))]
    blocks += [Heading(2, "Every claim of the paper"), Para(verdict_counts(results)),
               Para("Tests: exact McNemar on the paired episodes (collision), Wilcoxon "
                    "signed-rank on the paired seeds (average speed, minimum TTC, average "
                    "distance), Fisher's exact test on the pooled splits (formation success) "
                    "and Mann-Whitney U on the restored splits' times (formation time: splits "
                    "are not paired across methods). Holm's correction over all rows."),
               claims_table(results), Heading(2, "Figures")]
    for c in cases:
        blocks += [Image(p, f"{c.case.scenario}: {p.stem.replace('_', ' ')}") for p in c.plots]
    blocks.append(Para(f"Scenario slices, Case 1, seed chosen by the rule: {SEED_RULE}. "
                       f"{slice_note}"))
    blocks += [Image(p, p.stem.replace("_", " ")) for p in slices]
    if gif is not None:
        blocks.append(Image(gif, "the same seed, every slice method, animated"))
    return blocks
