"""Every comparison the paper's tables make, checked on our runs.

The paper's two tables (grdf.eval.paper) order its methods on every metric; the text
reads those orders as claims ("GRDF collides less than SiPLC and SuPLC", "SiPLC keeps the
shortest average distance", "GRDF-GT restores formation most often and fastest", ...).
Each ordered pair of a case's methods on a metric is one claim here: the paper's two
values, ours, whether our estimates order the same way, and a two-sided test on the paired
episodes (grdf.eval.paired), with Holm's correction over all claims of the report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from itertools import combinations
from typing import Any, NamedTuple

from grdf.baselines.registry import method_names
from grdf.eval import paired
from grdf.eval.paper import PAPER
from grdf.eval.report import LABELS, ROWS, formation_times

ALPHA = 0.05  # [-] family-wise error rate of the claims (Holm)
Records = Sequence[dict[str, Any]]


class Claim(NamedTuple):
    """The paper says ``metric`` of ``a`` is below (``<``) or above (``>``) that of ``b``."""

    scenario: str
    metric: str
    a: str
    b: str
    direction: str  # "<" or ">"
    paper_a: float
    paper_b: float

    def text(self) -> str:
        """The claim in words, e.g. ``collision rate: grdf < siplc``."""
        return f"{LABELS[self.metric]}: {self.a} {self.direction} {self.b}"


class ClaimResult(NamedTuple):
    """A claim checked on our episodes."""

    claim: Claim
    ours_a: float | None  # None: the method is missing or the metric undefined
    ours_b: float | None
    holds: bool | None  # our estimates order the same way (None: cannot tell)
    test: paired.TestResult | None
    p_holm: float | None
    verdict: str


def paper_claims(scenarios: Sequence[str] | None = None) -> list[Claim]:
    """Every pairwise order of the paper's tables (ties, of which there are none, skipped)."""
    out = []
    for scenario, table in PAPER.items():
        if scenarios is not None and scenario not in scenarios:
            continue
        metrics = [r.key for r in ROWS if any(r.key in v for v in table.values())]
        for metric in metrics:
            for a, b in combinations(table, 2):
                va, vb = table[a].get(metric), table[b].get(metric)
                if va is None or vb is None or va == vb:
                    continue
                out.append(Claim(scenario, metric, a, b, "<" if va < vb else ">", va, vb))
    return out


def _by_seed(records: Records, method: str, key: str) -> dict[int, float]:
    return {int(r["seed"]): (math.nan if r.get(key) is None else float(r[key]))
            for r in records if r["method"] == method}


def claim_test(claim: Claim, records: Records) -> paired.TestResult:
    """The two-sided test of one claim (see grdf.eval.paired for which test and why)."""
    a, b = claim.a, claim.b
    if claim.metric == "formation_success":
        def counts(m: str) -> tuple[int, int]:
            rs = [r for r in records if r["method"] == m]
            return (sum(int(r["formation_successes"]) for r in rs),
                    sum(int(r["formation_failures"]) for r in rs))
        return paired.fisher_pooled(*counts(a), *counts(b))
    if claim.metric == "formation_time":
        def restored(m: str) -> Any:
            return formation_times([r for r in records if r["method"] == m], censored=False)
        return paired.mann_whitney(restored(a), restored(b))
    xa, xb = _by_seed(records, a, claim.metric), _by_seed(records, b, claim.metric)
    seeds = sorted(set(xa) & set(xb))
    va, vb = [xa[s] for s in seeds], [xb[s] for s in seeds]
    if claim.metric == "collision":
        return paired.mcnemar_exact([int(v) for v in va], [int(v) for v in vb])
    return paired.wilcoxon_paired(va, vb)


def verdict(holds: bool | None, p_holm: float | None, missing: Sequence[str]) -> str:
    """The row's verdict in words."""
    if missing:
        known = method_names()
        return "not run: " + ", ".join(f"{m} {'not selected' if m in known else 'missing'}"
                                       for m in missing)
    if holds is None:
        return "undefined here"
    sig = p_holm is not None and p_holm < ALPHA
    if holds:
        return "holds, significant" if sig else "same direction, not significant"
    return "reversed, significant" if sig else "reversed, not significant"


def check_claims(claims: Sequence[Claim], records: Mapping[str, Records],
                 estimates: Mapping[str, Mapping[str, Mapping[str, Any]]],
                 present: Mapping[str, Sequence[str]]) -> list[ClaimResult]:
    """Check every claim: ``records`` and ``estimates`` (grdf.eval.report.summarise_records)
    per scenario, ``present`` the methods that ran per scenario; Holm over all tests."""
    partial: list[tuple[Claim, float | None, float | None, bool | None,
                        paired.TestResult | None, list[str]]] = []
    for c in claims:
        missing = [m for m in (c.a, c.b) if m not in present[c.scenario]]
        if missing:
            partial.append((c, None, None, None, None, missing))
            continue
        est = estimates[c.scenario]
        oa, ob = est[c.a][c.metric]["mean"], est[c.b][c.metric]["mean"]
        defined = oa is not None and ob is not None and math.isfinite(oa) and math.isfinite(ob)
        holds = None if not defined or oa == ob else (oa < ob) == (c.direction == "<")
        partial.append((c, oa, ob, holds, claim_test(c, records[c.scenario]), missing))
    adjusted = paired.holm([math.nan if t is None else t.p for *_, t, _ in partial])
    return [ClaimResult(c, oa, ob, holds, t, None if math.isnan(ph) else ph,
                        verdict(holds, None if math.isnan(ph) else ph, missing))
            for (c, oa, ob, holds, t, missing), ph in zip(partial, adjusted)]
