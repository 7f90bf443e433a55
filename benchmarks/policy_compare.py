"""Does a policy differ from another on the same seeds?  A paired comparison of two policies
of one method (e.g. the shipped one against a longer training run) in both cases.

    python benchmarks/policy_compare.py --method grdf --policy runs/long/grdf/policy \
        [--against shipped | --against OTHER_STEM] [--cases cut-in,hard-brake] [--episodes 100]
        [--workers 2] [--out runs/compare]

Runs ``grdf evaluate --method M@A,M@B`` (``shipped`` = the method's shipped policy) on seeds
0..N-1 of ``cut-in`` and ``hard-brake`` (resumable, one directory per case under ``--out``) and
prints one markdown table: both estimates per metric and case, and the two-sided paired test
that ``grdf reproduce`` uses for a claim (grdf.eval.paired: exact McNemar for collisions,
Wilcoxon signed-rank for the per-episode numbers, Fisher / Mann-Whitney on the pooled splits
for formation), without a multiple-testing correction (the rows are read one by one).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from grdf.cli import main as grdf_main
from grdf.eval.claims import Claim, claim_test
from grdf.eval.report import LABELS, summarise_records
from grdf.eval.reproduce import CASES as REPRODUCE_CASES
from grdf.eval.runner import RECORD_FIELDS
from grdf.eval.state import read_records

CASES = tuple(c.scenario for c in REPRODUCE_CASES)
METRICS = ("collision", "avg_speed", "min_ttc", "avg_distance", "formation_success",
           "formation_time")


def run_case(case: str, methods: list[str], episodes: int, workers: int, out: Path) -> list[dict]:
    """Evaluate ``methods`` on one case (resuming in ``out/case``) and return its records."""
    d = out / case
    code = grdf_main(["evaluate", "--scenario", case, "--method", ",".join(methods),
                      "--episodes", str(episodes), "--workers", str(workers), "--out", str(d),
                      "--quiet"])  # fmt: skip
    if code != 0:
        raise SystemExit(code)
    return read_records(d, RECORD_FIELDS)


def _f(x: float | None) -> str:
    """Three decimals, or a dash for a missing or undefined value."""
    return "–" if x is None or x != x else f"{x:.3f}"


def case_rows(case: str, records: list[dict], a: str, b: str) -> list[str]:
    """Markdown rows of one case: metric, a's and b's estimate, the test and its p-value."""
    est = summarise_records(records, [a, b], case)
    rows = []
    for metric in METRICS:
        ea, eb = est[a][metric]["mean"], est[b][metric]["mean"]
        t = claim_test(Claim(case, metric, a, b, "<", 0.0, 0.0), records)
        rows.append(f"| {case} | {LABELS[metric]} | {_f(ea)} | {_f(eb)} | {t.name} "
                    f"({t.note or t.n}) | {_f(t.p)} |")
    return rows


def main(argv: list[str] | None = None) -> None:
    """Evaluate both policies in both cases and print the paired table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--method", required=True, choices=("grdf", "grdf-gt", "rrl"))
    ap.add_argument("--policy", required=True, help="stem of a policy.npz + policy.json")
    ap.add_argument("--against", default="shipped", help="'shipped' or another policy stem")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated, of " + ", ".join(CASES))
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="runs/compare")
    args = ap.parse_args(argv)
    a = args.method if args.against == "shipped" else f"{args.method}@{args.against}"
    b = f"{args.method}@{args.policy}"
    out = Path(args.out)
    lines = [f"| case | metric | {a} | {b} | paired test (two-sided) | p |",
             "|---|---|---|---|---|---|"]
    cases = args.cases.split(",")
    if any(c not in CASES for c in cases):
        ap.error(f"--cases: comma-separated, each one of {', '.join(CASES)}")
    for case in cases:
        lines += case_rows(case, run_case(case, [a, b], args.episodes, args.workers, out), a, b)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
