"""The paper's claims are every pairwise order of its tables; each is checked on records."""

from __future__ import annotations

import pytest

from grdf.eval.claims import check_claims, paper_claims
from grdf.eval.report import summarise_records
from grdf.eval.reproduce import slice_seed


def test_every_order_of_both_tables_is_a_claim() -> None:
    claims = paper_claims()
    # Case 1: 4 metrics x 3 pairs; Case 2: 6 metrics x 3 pairs; no ties in the tables
    assert len([c for c in claims if c.scenario == "cut-in"]) == 12
    assert len([c for c in claims if c.scenario == "hard-brake"]) == 18
    by = {(c.scenario, c.metric, c.a, c.b): c.direction for c in claims}
    assert by[("cut-in", "collision", "siplc", "grdf")] == ">"  # 0.884 vs 0.021
    assert by[("cut-in", "avg_distance", "siplc", "suplc")] == "<"  # 7.39 vs 9.57
    assert by[("hard-brake", "formation_time", "grdf", "grdf-gt")] == ">"  # 6.16 vs 4.56
    assert by[("hard-brake", "min_ttc", "rrl", "grdf")] == ">"  # 6.50 vs 4.13


def records(method: str, collisions: list[int], speeds: list[float]) -> list[dict]:
    return [{"method": method, "seed": s, "collision": float(c), "avg_speed": v,
             "min_ttc": 5.0, "avg_distance": 10.0, "formation_successes": 0,
             "formation_failures": 0, "formation_times": [], "formation_censored": []}
            for s, (c, v) in enumerate(zip(collisions, speeds))]


def test_claims_checked_with_direction_test_and_missing() -> None:
    # siplc collides in 10 of 10 seeds, suplc in none: the paper says siplc < suplc
    recs = records("siplc", [1] * 10, [20.0 + s for s in range(10)]) + \
        records("suplc", [0] * 10, [21.0 + s for s in range(10)])
    summary = summarise_records(recs, ["siplc", "suplc"], "cut-in")
    claims = [c for c in paper_claims(["cut-in"]) if c.metric in ("collision", "avg_speed")]
    results = {(r.claim.metric, r.claim.a, r.claim.b): r for r in check_claims(
        claims, {"cut-in": recs}, {"cut-in": summary}, {"cut-in": ["siplc", "suplc"]})}
    col = results[("collision", "siplc", "suplc")]
    assert col.holds is False and col.test is not None and col.test.name == "McNemar exact"
    assert col.test.p == pytest.approx(2 / 2**10)  # all ten pairs discordant one way
    assert col.verdict == "reversed, significant"
    speed = results[("avg_speed", "siplc", "suplc")]  # paper: siplc 24.47 > suplc 24.08
    assert speed.holds is False and speed.test is not None and speed.test.name == "Wilcoxon signed-rank"
    assert speed.test.p == pytest.approx(2 / 2**10)  # every difference -1: exact, extreme
    # grdf is a registry method, only not among the methods run here
    assert results[("collision", "siplc", "grdf")].verdict == "not run: grdf not selected"
    assert results[("collision", "siplc", "grdf")].p_holm is None
    # Holm over the 2 tested claims: both p = 2/1024, adjusted 2 x that
    assert col.p_holm == pytest.approx(4 / 2**10)


def test_slice_seed_rule() -> None:
    recs = [{"method": m, "seed": s, "collision": c} for m, s, c in [
        ("siplc", 0, 1), ("suplc", 0, 0), ("grdf", 0, 0),  # one baseline only
        ("siplc", 1, 1), ("suplc", 1, 1), ("grdf", 1, 1),  # GRDF collides too
        ("siplc", 2, 1), ("suplc", 2, 1), ("grdf", 2, 0),  # the rule's first choice
    ]]
    assert slice_seed(recs, 0)[0] == 2
    assert slice_seed([r for r in recs if r["seed"] != 2], 0)[0] == 0  # second choice
    no_grdf = [r for r in recs if r["method"] != "grdf"]
    assert slice_seed(no_grdf, 0)[0] == 1  # both baselines collide
    assert slice_seed([{"method": "siplc", "seed": 3, "collision": 0}], 3) == \
        (3, "no seed matched the rule: the base seed")
