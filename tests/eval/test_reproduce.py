"""``grdf reproduce`` end to end on a tiny budget: every claim a row, the figures, resumable."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from grdf.cli import main
from grdf.eval.claims import paper_claims
from grdf.eval.reproduce import available

# The fast methods, plus those of the paper without a shipped policy (listed as missing, not run)
MISSING = [m for m in ("grdf", "grdf-gt", "rrl") if not available(m)]
ARGV = ["reproduce", "--method", ",".join(["siplc", "suplc", "keep-lane", *MISSING]),
        "--episodes", "2", "--duration", "2", "--workers", "1", "--quiet"]


def episode_lines(out: Path) -> int:
    return sum(len((out / s / "episodes.jsonl").read_text().splitlines())
               for s in ("cut-in", "hard-brake"))


@pytest.mark.slow  # ~20 s: both cases, every claim and figure
def test_reproduce_writes_every_claim_and_figure_and_resumes(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rep"
    assert main([*ARGV, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "wall time" in printed and "claims" in printed
    report = (out / "REPORT.md").read_text()
    claims = paper_claims()
    rows = [line for line in report.splitlines() if re.match(r"\| (cut-in|hard-brake) \| ", line)]
    assert len(rows) == len(claims) == 30
    for c in claims:
        assert any(c.text() in r for r in rows), c.text()
    if MISSING:
        assert "**Missing methods**" in report and all(m in report for m in MISSING)
    # the paper's tables with ours beside, all methods' tables, the figures
    assert report.count("siplc paper | siplc ours") == 1
    for scenario in ("cut-in", "hard-brake"):
        for fig in ("box_avg_speed", "box_min_ttc", "violin_avg_distance",
                    "violin_formation_time"):
            assert (out / scenario / f"{fig}.png").stat().st_size > 5000
            assert f"({scenario}/{fig}.png)" in report
    slices = sorted((out / "figures").glob("slices_*_seed*.png"))
    assert {p.name.split("_")[1] for p in slices} == {"siplc", "suplc"}
    gif = next((out / "figures").glob("case1_seed*.gif"))
    assert gif.read_bytes()[:3] == b"GIF"
    html = (out / "report.html").read_text()
    assert "<table>" in html and "data:image/gif;base64," in html
    assert not re.search(r"src='(?!data:)", html)  # self-contained
    before = episode_lines(out)
    assert before == 2 * 3 * 2
    assert main([*ARGV, "--out", str(out)]) == 0  # a rerun resumes: no episode added
    assert episode_lines(out) == before


@pytest.mark.parametrize("reversed_, word", [(0, "are"), (1, "is"), (2, "are")])
def test_verdict_line_counts_by_hand(reversed_: int, word: str) -> None:
    """The summary line counts what the rows say: 4 claims, one unchecked, one holding
    significantly, one holding weakly, ``reversed_`` of the rest significantly reversed."""
    from grdf.eval.claims import ClaimResult
    from grdf.eval.paired import TestResult
    from grdf.eval.reproduce import verdict_counts

    c = paper_claims()[0]
    t = TestResult("McNemar exact", 0.01, 100)
    rows = [ClaimResult(c, None, None, None, None, None, "missing"),
            ClaimResult(c, 0.1, 0.2, True, t, 0.01, "holds"),
            ClaimResult(c, 0.1, 0.2, True, t, 0.5, "same direction")]
    rows += [ClaimResult(c, 0.2, 0.1, False, t, 0.01, "reversed")] * reversed_
    rows += [ClaimResult(c, 0.2, 0.1, False, t, 0.9, "reversed, n.s.")] * (2 - reversed_)
    line = verdict_counts(rows)
    assert line.startswith(f"Of the paper's {len(rows)} claims, {len(rows) - 1} could be checked")
    assert "the direction holds in 2, significantly (Holm, family-wise α = 0.05) in 1;" in line
    assert line.endswith(f"; {reversed_} {word} significantly reversed.")
